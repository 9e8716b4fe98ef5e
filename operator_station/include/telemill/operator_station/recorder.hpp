#pragma once
// The recorder: every haptic-loop and analysis-loop sample, to CSV files a
// person can load in pandas or MATLAB (one header row, units in the column
// names, one row per sample, empty field = missing).
//
// The loops push plain records into SPSC rings (never blocking; a full ring
// counts a drop). A writer drains the rings: a background thread in real
// time, or the lock-step driver between scheduler chunks, so a simulated run
// loses nothing however fast it goes. Any drop makes the run's summary fail.
//
// Files in the recording directory:
//   haptic.csv    one row per haptic-loop iteration
//   analysis.csv  one row per analysis-loop iteration
//   meta.json     profiles, scene, rates, gains, seed (written by the app)

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>

#include "telemill/core/spsc_ring.hpp"
#include "telemill/operator_station/snapshots.hpp"

namespace telemill {

class Recorder {
 public:
  // Creates `dir` if needed and opens both files (throws std::runtime_error
  // naming the path when it cannot).
  Recorder(const std::filesystem::path& dir, std::size_t haptic_capacity = 1u << 15,
           std::size_t analysis_capacity = 1u << 12);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // Producer side (one thread each). Never block; false means dropped.
  bool push(const HapticRecord& r) noexcept;
  bool push(const AnalysisRecord& r) noexcept;

  // Consumer side.
  void start_writer();  // background thread draining every few ms
  void stop_writer();   // joins, then drains what is left
  std::size_t drain();  // writes everything queued now; returns rows written
  void flush();

  std::size_t haptic_fill() const noexcept { return haptic_.size(); }
  std::size_t haptic_capacity() const noexcept { return haptic_.capacity(); }
  std::uint64_t haptic_drops() const noexcept { return haptic_drops_.load(std::memory_order_relaxed); }
  std::uint64_t analysis_drops() const noexcept { return analysis_drops_.load(std::memory_order_relaxed); }
  std::uint64_t drops() const noexcept { return haptic_drops() + analysis_drops(); }
  std::uint64_t haptic_rows() const noexcept { return haptic_rows_; }
  std::uint64_t analysis_rows() const noexcept { return analysis_rows_; }
  const std::filesystem::path& dir() const noexcept { return dir_; }

  // Writes a small text file next to the CSVs (meta.json, summary.json).
  void write_text(const std::string& file_name, const std::string& text) const;

  static const char* haptic_header();
  static const char* analysis_header();

 private:
  void write_row(const HapticRecord& r);
  void write_row(const AnalysisRecord& r);

  std::filesystem::path dir_;
  std::FILE* haptic_file_{nullptr};
  std::FILE* analysis_file_{nullptr};
  SpscRing<HapticRecord> haptic_;
  SpscRing<AnalysisRecord> analysis_;
  std::atomic<std::uint64_t> haptic_drops_{0};
  std::atomic<std::uint64_t> analysis_drops_{0};
  std::uint64_t haptic_rows_{0};
  std::uint64_t analysis_rows_{0};
  std::atomic<bool> stop_{false};
  std::thread writer_;
};

}  // namespace telemill
