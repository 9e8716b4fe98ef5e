#include "telemill/operator_station/replay.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

namespace telemill {
namespace {

[[noreturn]] void fail(const std::string& src, std::size_t line, const std::string& what) {
  throw ReplayError(src + ":" + std::to_string(line) + ": " + what);
}

// Splits one line on commas into views (no allocation beyond the vector).
void split(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      out.push_back(line.substr(start));
      return;
    }
    out.push_back(line.substr(start, comma - start));
    start = comma + 1;
  }
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

bool parse_double(std::string_view s, double& out) {
  s = trim(s);
  if (s.empty()) return false;
  if (s.front() == '+') s.remove_prefix(1);
  const char* end = s.data() + s.size();
  const auto res = std::from_chars(s.data(), end, out);
  return res.ec == std::errc{} && res.ptr == end;
}

std::string shown(std::string_view s) {
  std::string r(s.substr(0, 40));
  for (char& c : r) {
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e) c = '?';
  }
  return "'" + r + (s.size() > 40 ? "...'" : "'");
}

}  // namespace

std::vector<TimedPoint> parse_replay(std::string_view text, const std::string& src) {
  static constexpr const char* kCols[4] = {"t_s", "p_H_x_mm", "p_H_y_mm", "p_H_z_mm"};
  std::vector<TimedPoint> pts;
  std::vector<std::string_view> fields;
  std::size_t idx[4] = {0, 0, 0, 0};
  std::size_t ncols = 0;
  bool have_header = false;
  std::size_t line_no = 0;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string_view::npos) nl = text.size();
    const std::string_view line = trim(text.substr(pos, nl - pos));
    ++line_no;
    pos = nl + 1;
    if (line.empty() || line.front() == '#') {
      if (nl == text.size()) break;
      continue;
    }
    split(line, fields);
    if (!have_header) {
      ncols = fields.size();
      for (int c = 0; c < 4; ++c) {
        bool found = false;
        for (std::size_t f = 0; f < fields.size(); ++f) {
          if (trim(fields[f]) == kCols[c]) {
            if (found) fail(src, line_no, std::string("header names column '") + kCols[c] + "' twice");
            idx[c] = f;
            found = true;
          }
        }
        if (!found) {
          fail(src, line_no,
               std::string("header has no column '") + kCols[c] + "' (need t_s, p_H_x_mm, p_H_y_mm, p_H_z_mm)");
        }
      }
      have_header = true;
    } else {
      if (fields.size() != ncols) {
        fail(src, line_no,
             "expected " + std::to_string(ncols) + " fields like the header, found " + std::to_string(fields.size()));
      }
      double v[4];
      for (int c = 0; c < 4; ++c) {
        if (!parse_double(fields[idx[c]], v[c]) || !std::isfinite(v[c])) {
          fail(src, line_no,
               std::string("column ") + kCols[c] + ": " + shown(fields[idx[c]]) + " is not a finite number");
        }
      }
      if (!pts.empty() && !(v[0] > pts.back().t_s)) {
        fail(src, line_no,
             "time " + std::to_string(v[0]) + " s does not increase (previous " + std::to_string(pts.back().t_s) +
                 " s)");
      }
      pts.push_back(TimedPoint{v[0], HapticPoint(v[1], v[2], v[3])});
    }
    if (nl == text.size()) break;
  }
  if (!have_header) fail(src, line_no, "empty file: no header row");
  if (pts.size() < 2) fail(src, line_no, "need at least two samples, found " + std::to_string(pts.size()));
  return pts;
}

std::vector<TimedPoint> load_replay(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw ReplayError(file.string() + ": cannot open replay file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_replay(ss.str(), file.string());
}

ReplayDevice::ReplayDevice(const Clock& clock, double max_force_n, std::vector<TimedPoint> knots,
                           std::string source_name, DeviceTiming timing)
    : HapticDevice(clock, max_force_n, timing), source_(std::move(source_name)) {
  if (knots.size() < 2) throw ReplayError(source_ + ": need at least two samples");
  t_offset_s_ = knots.front().t_s;
  for (auto& k : knots) k.t_s -= t_offset_s_;
  path_ = HandTrajectory(std::move(knots));
}

std::string ReplayDevice::describe() const {
  return "replay of " + source_ + " (" + std::to_string(path_.knots().size()) + " samples, " +
         std::to_string(path_.duration_s()) + " s)";
}

Status ReplayDevice::backend_read(MonoTime now, DeviceSample& out) noexcept {
  if (!started_) {
    started_ = true;
    t0_ = now;
  }
  path_.sample(to_seconds(now - t0_), out.p_H, out.v_H);
  out.t = now;
  out.button = false;
  return Status::ok;
}

Status ReplayDevice::backend_write(const HapticForce&, MonoTime) noexcept {
  return Status::ok;
}

}  // namespace telemill
