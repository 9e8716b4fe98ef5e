#include "telemill/operator_station/recorder.hpp"

#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstring>
#include <fstream>
#include <stdexcept>

namespace telemill {
namespace {

// Formatting with std::to_chars: shortest text that reads back to the same
// double, independent of locale, so recordings compare byte for byte.
struct Line {
  char buf[1024];
  char* p = buf;
  void d(double v) {
    p = std::to_chars(p, buf + sizeof(buf), v).ptr;
    *p++ = ',';
  }
  void i(std::int64_t v) {
    p = std::to_chars(p, buf + sizeof(buf), v).ptr;
    *p++ = ',';
  }
  void u(std::uint64_t v) {
    p = std::to_chars(p, buf + sizeof(buf), v).ptr;
    *p++ = ',';
  }
  void empty() { *p++ = ','; }
  void xyz(const Xyz& a) {
    d(a[0]);
    d(a[1]);
    d(a[2]);
  }
  void t(std::int64_t ns) { d(static_cast<double>(ns) * 1e-9); }
  void end(std::FILE* f) {
    p[-1] = '\n';  // replace the trailing comma
    std::fwrite(buf, 1, static_cast<std::size_t>(p - buf), f);
  }
};

std::FILE* open_csv(const std::filesystem::path& file, const char* header) {
  std::FILE* f = std::fopen(file.c_str(), "wb");
  if (f == nullptr) {
    throw std::runtime_error("recorder: cannot create " + file.string() + ": " + std::strerror(errno));
  }
  std::fputs(header, f);
  std::fputc('\n', f);
  return f;
}

}  // namespace

const char* Recorder::haptic_header() {
  return "t_s,p_H_x_mm,p_H_y_mm,p_H_z_mm,v_H_x_mm_s,v_H_y_mm_s,v_H_z_mm_s,"
         "grip_M_x_mm,grip_M_y_mm,grip_M_z_mm,tool_H_x_mm,tool_H_y_mm,tool_H_z_mm,"
         "tool_M_x_mm,tool_M_y_mm,tool_M_z_mm,f_H_x_n,f_H_y_n,f_H_z_n,"
         "tool_flags,device_status,saturated,fault,wake_late_s,period_s,body_s";
}

const char* Recorder::analysis_header() {
  return "t_s,target_M_x_mm,target_M_y_mm,target_M_z_mm,tool_M_x_mm,tool_M_y_mm,tool_M_z_mm,"
         "step_M_x_mm,step_M_y_mm,step_M_z_mm,flags,step_status,session,sequence,clutch,link_up,grip_valid,"
         "machine_rx_s,machine_M_x_mm,machine_M_y_mm,machine_M_z_mm,machine_state,scale,body_s";
}

Recorder::Recorder(const std::filesystem::path& dir, std::size_t haptic_capacity, std::size_t analysis_capacity)
    : dir_(dir), haptic_(haptic_capacity), analysis_(analysis_capacity) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::runtime_error("recorder: cannot create directory " + dir.string() + ": " + ec.message());
  haptic_file_ = open_csv(dir / "haptic.csv", haptic_header());
  try {
    analysis_file_ = open_csv(dir / "analysis.csv", analysis_header());
  } catch (...) {
    std::fclose(haptic_file_);
    throw;
  }
}

Recorder::~Recorder() {
  stop_writer();
  drain();
  if (haptic_file_ != nullptr) std::fclose(haptic_file_);
  if (analysis_file_ != nullptr) std::fclose(analysis_file_);
}

bool Recorder::push(const HapticRecord& r) noexcept {
  if (haptic_.try_push(r)) return true;
  haptic_drops_.fetch_add(1, std::memory_order_relaxed);
  return false;
}

bool Recorder::push(const AnalysisRecord& r) noexcept {
  if (analysis_.try_push(r)) return true;
  analysis_drops_.fetch_add(1, std::memory_order_relaxed);
  return false;
}

void Recorder::write_row(const HapticRecord& r) {
  Line l;
  l.t(r.t_ns);
  l.xyz(r.p_H);
  l.xyz(r.v_H);
  l.xyz(r.grip_M);
  l.xyz(r.tool_H);
  l.xyz(r.tool_M);
  l.xyz(r.f_H);
  l.u(r.tool_flags);
  l.u(r.device_status);
  l.u(r.saturated ? 1u : 0u);
  l.u(r.fault ? 1u : 0u);
  l.t(r.wake_late_ns);
  l.t(r.period_ns);
  l.t(r.body_ns);
  l.end(haptic_file_);
  ++haptic_rows_;
}

void Recorder::write_row(const AnalysisRecord& r) {
  Line l;
  l.t(r.t_ns);
  l.xyz(r.target_M);
  l.xyz(r.tool_M);
  l.xyz(r.step_M);
  l.u(r.flags);
  l.u(r.step_status);
  l.u(r.session);
  l.u(r.sequence);
  l.u(r.clutch ? 1u : 0u);
  l.u(r.link_up ? 1u : 0u);
  l.u(r.grip_valid ? 1u : 0u);
  if (r.has_machine) {
    l.t(r.machine_rx_ns);
    l.xyz(r.machine_M);
    l.u(r.machine_state);
  } else {
    for (int k = 0; k < 5; ++k) l.empty();  // missing: NaN in pandas and MATLAB
  }
  l.d(r.scale);
  l.t(r.body_ns);
  l.end(analysis_file_);
  ++analysis_rows_;
}

std::size_t Recorder::drain() {
  std::size_t n = 0;
  HapticRecord h;
  while (haptic_.try_pop(h)) {
    write_row(h);
    ++n;
  }
  AnalysisRecord a;
  while (analysis_.try_pop(a)) {
    write_row(a);
    ++n;
  }
  return n;
}

void Recorder::flush() {
  if (haptic_file_ != nullptr) std::fflush(haptic_file_);
  if (analysis_file_ != nullptr) std::fflush(analysis_file_);
}

void Recorder::start_writer() {
  if (writer_.joinable()) return;
  stop_.store(false, std::memory_order_release);
  writer_ = std::thread([this] {
    // The ring holds ~8 s at 4 kHz; waking every 5 ms keeps it nearly empty.
    while (!stop_.load(std::memory_order_acquire)) {
      if (drain() == 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  });
}

void Recorder::stop_writer() {
  stop_.store(true, std::memory_order_release);
  if (writer_.joinable()) writer_.join();
  drain();
  flush();
}

void Recorder::write_text(const std::string& file_name, const std::string& text) const {
  const auto path = dir_ / file_name;
  std::ofstream out(path, std::ios::binary);
  out << text;
  if (!out) throw std::runtime_error("recorder: cannot write " + path.string());
}

}  // namespace telemill
