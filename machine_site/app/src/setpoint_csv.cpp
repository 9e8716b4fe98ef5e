#include "telemill/machine_site/setpoint_csv.hpp"

#include <charconv>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace telemill::machine_site {
namespace {

[[noreturn]] void fail(const std::string& source, std::size_t line, const std::string& what) {
  throw std::runtime_error(source + ":" + std::to_string(line) + ": " + what);
}

template <typename T>
T parse_field(const std::string& f, const std::string& source, std::size_t line, const char* name) {
  T v{};
  const char* b = f.data();
  const char* e = f.data() + f.size();
  while (b < e && *b == ' ') ++b;
  while (e > b && (e[-1] == ' ' || e[-1] == '\r')) --e;
  const auto [p, ec] = std::from_chars(b, e, v);
  if (ec != std::errc{} || p != e) fail(source, line, std::string(name) + ": cannot parse '" + f + "'");
  return v;
}

}  // namespace

std::vector<TimedSetpoint> parse_setpoint_csv(const std::string& text, const std::string& source,
                                              std::uint32_t machine_id) {
  std::vector<TimedSetpoint> out;
  std::istringstream in(text);
  std::string line;
  std::size_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#' || line.rfind("rx_s", 0) == 0 || line == "\r") continue;
    std::vector<std::string> f;
    std::string cell;
    std::istringstream ls(line);
    while (std::getline(ls, cell, ',')) f.push_back(cell);
    if (f.size() != 8)
      fail(source, n,
           "expected 8 fields (rx_s,session_id,sequence,source_time_ns,period_ns,x_mm,y_mm,z_mm), got " +
               std::to_string(f.size()));
    TimedSetpoint t;
    t.rx_s = parse_field<double>(f[0], source, n, "rx_s");
    t.sp.machine_id = machine_id;
    t.sp.session_id = parse_field<std::uint64_t>(f[1], source, n, "session_id");
    t.sp.sequence = parse_field<std::uint64_t>(f[2], source, n, "sequence");
    t.sp.source_time_ns = parse_field<std::int64_t>(f[3], source, n, "source_time_ns");
    t.sp.period_ns = parse_field<std::int64_t>(f[4], source, n, "period_ns");
    t.sp.p_M = MachinePoint(parse_field<double>(f[5], source, n, "x_mm"), parse_field<double>(f[6], source, n, "y_mm"),
                            parse_field<double>(f[7], source, n, "z_mm"));
    if (!out.empty() && t.rx_s < out.back().rx_s) fail(source, n, "rx_s goes backwards");
    out.push_back(t);
  }
  return out;
}

std::vector<TimedSetpoint> load_setpoint_csv(const std::filesystem::path& file, std::uint32_t machine_id) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error(file.string() + ": cannot open the setpoint file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_setpoint_csv(ss.str(), file.string(), machine_id);
}

std::string format_setpoint_csv(const std::vector<TimedSetpoint>& stream) {
  std::string out = "rx_s,session_id,sequence,source_time_ns,period_ns,x_mm,y_mm,z_mm\n";
  char buf[256];
  for (const TimedSetpoint& t : stream) {
    std::snprintf(buf, sizeof buf, "%.9f,%llu,%llu,%lld,%lld,%.17g,%.17g,%.17g\n", t.rx_s,
                  static_cast<unsigned long long>(t.sp.session_id), static_cast<unsigned long long>(t.sp.sequence),
                  static_cast<long long>(t.sp.source_time_ns), static_cast<long long>(t.sp.period_ns), t.sp.p_M.x(),
                  t.sp.p_M.y(), t.sp.p_M.z());
    out += buf;
  }
  return out;
}

void CsvReplay::before_cycle(MonoTime now) noexcept {
  while (next_ < stream_.size()) {
    const MonoTime rx = start_ + seconds_to_nanos(stream_[next_].rx_s);
    if (rx > now) break;
    inbox_.on_setpoint(stream_[next_].sp, rx);
    ++next_;
  }
}

MonoTime CsvReplay::end_time() const noexcept {
  return stream_.empty() ? start_ : start_ + seconds_to_nanos(stream_.back().rx_s);
}

}  // namespace telemill::machine_site
