// Recorder format and the pictures made from it.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <vector>

#include "run_setup.hpp"
#include "telemill/plot/csv_table.hpp"
#include "telemill/plot/figures.hpp"

namespace telemill {
namespace {

std::string slurp(const std::filesystem::path& f) {
  std::ifstream in(f, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

const std::string kTmp = TELEMILL_OS_TEST_TMP;

TEST(Recorder, EveryLoopSampleWithUnitsInTheHeader) {
  RunSpec spec;
  spec.task = "trace-bump";
  spec.duration_s = 5.0;
  spec.record_dir = kTmp + "/rec_format";
  auto run = make_run(spec);
  run->run();
  const plot::CsvTable h = plot::CsvTable::load(spec.record_dir / "haptic.csv");
  const plot::CsvTable a = plot::CsvTable::load(spec.record_dir / "analysis.csv");
  // 5 s at 1 kHz and 30 Hz, both loops starting at t = 0.
  EXPECT_EQ(h.rows(), 5001u);
  EXPECT_EQ(a.rows(), 151u);
  EXPECT_EQ(h.rows(), run->app->haptic_loop().stats().steps);
  EXPECT_EQ(run->app->recorder()->drops(), 0u);
  for (const char* c : {"t_s", "p_H_x_mm", "tool_M_z_mm", "f_H_z_n", "wake_late_s", "body_s"})
    EXPECT_TRUE(h.has(c)) << c;
  for (const char* c : {"target_M_x_mm", "flags", "session", "sequence", "machine_M_x_mm"}) EXPECT_TRUE(a.has(c)) << c;
  // Consecutive haptic samples are one period apart: nothing lost.
  const auto& t = h.col("t_s");
  for (std::size_t i = 1; i < t.size(); ++i) ASSERT_NEAR(t[i] - t[i - 1], 1e-3, 1e-12) << i;
  EXPECT_NE(slurp(spec.record_dir / "meta.json").find("\"sphere_radius_mm\""), std::string::npos);
}

TEST(Plot, MakesTheThreePictures) {
  RunSpec spec;
  spec.task = "trace-bump";
  spec.record_dir = kTmp + "/rec_plot";
  auto run = make_run(spec);
  run->run();
  const auto files = plot::make_figures(spec.record_dir, kTmp + "/rec_plot_out");
  ASSERT_EQ(files.size(), 3u);
  for (const auto& f : files) {
    const std::string s = slurp(f);
    EXPECT_EQ(s.rfind("<?xml", 0), 0u) << f;
    EXPECT_NE(s.find("</svg>"), std::string::npos) << f;
    EXPECT_NE(s.find("<polyline"), std::string::npos) << f;
  }
  const std::string traj = slurp(files[0]);
  EXPECT_NE(traj.find("virtual tool"), std::string::npos);
  EXPECT_NE(traj.find("machine reported"), std::string::npos) << "loopback status should be drawn";
  EXPECT_NE(traj.find("sphere bump"), std::string::npos);
  EXPECT_NE(slurp(files[1]).find("device force limit"), std::string::npos);
  EXPECT_NE(slurp(files[2]).find("100 Hz"), std::string::npos);
}

// The numbers a picture prints as text (tick labels), all of them.
std::vector<double> numbers_in(const std::string& svg) {
  std::vector<double> out;
  for (std::size_t at = svg.find('>'); at != std::string::npos; at = svg.find('>', at + 1)) {
    const std::size_t end = svg.find("</text>", at);
    if (end == std::string::npos) break;
    const std::string s = svg.substr(at + 1, end - at - 1);
    if (s.empty() || s.find_first_not_of("-0123456789.") != std::string::npos) continue;
    out.push_back(std::stod(s));
  }
  return out;
}

// Every t_s of a recording's CSV moved by `offset_s`, as a real-time run
// stamps CLOCK_MONOTONIC (seconds since boot).
void shift_time(const std::filesystem::path& csv, double offset_s) {
  std::ifstream in(csv);
  std::string header, line, out;
  std::getline(in, header);
  ASSERT_EQ(header.rfind("t_s,", 0), 0u) << csv;
  out = header + "\n";
  while (std::getline(in, line)) {
    const std::size_t c = line.find(',');
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.9f", std::stod(line.substr(0, c)) + offset_s);
    out += buf + line.substr(c) + "\n";
  }
  in.close();
  std::ofstream(csv) << out;
}

TEST(Plot, TimeRunsFromTheRunsStartNotTheMonotonicClock) {
  RunSpec spec;
  spec.task = "trace-bump";
  spec.duration_s = 8.0;
  spec.record_dir = kTmp + "/rec_plot_mono";
  make_run(spec)->run();
  shift_time(spec.record_dir / "haptic.csv", 452.0);
  shift_time(spec.record_dir / "analysis.csv", 452.0);
  const auto files = plot::make_figures(spec.record_dir, kTmp + "/rec_plot_mono_out");
  const std::string svg = slurp(files[1]);
  EXPECT_NE(svg.find("time since the run's start (s)"), std::string::npos);
  const std::vector<double> ticks = numbers_in(svg);
  ASSERT_FALSE(ticks.empty());
  // 8 s of run, forces of a few newtons: no label near 452.
  EXPECT_LE(*std::max_element(ticks.begin(), ticks.end()), 10.0);
  EXPECT_NE(std::find(ticks.begin(), ticks.end(), 0.0), ticks.end()) << "the axis starts at 0";
}

TEST(Plot, SamplingIsTitledByWhereTheRunWas) {
  RunSpec spec;
  spec.task = "trace-bump";
  spec.record_dir = kTmp + "/rec_plot_top";
  make_run(spec)->run();
  EXPECT_NE(slurp(plot::make_figures(spec.record_dir, kTmp + "/rec_plot_top_out")[2]).find("near the top of the bump"),
            std::string::npos);
  // A plane scan has no bump to reach: the middle of the run, titled so.
  spec.task = "plane-scan";
  spec.record_dir = kTmp + "/rec_plot_plane";
  make_run(spec)->run();
  std::string svg = slurp(plot::make_figures(spec.record_dir, kTmp + "/rec_plot_plane_out")[2]);
  EXPECT_EQ(svg.find("top of the bump"), std::string::npos);
  EXPECT_NE(svg.find("Haptic point mid-run ("), std::string::npos);
  // On the bump scene, but stopped before the trace gets to the top.
  spec.task = "trace-bump";
  spec.duration_s = 2.0;
  spec.record_dir = kTmp + "/rec_plot_short";
  make_run(spec)->run();
  svg = slurp(plot::make_figures(spec.record_dir, kTmp + "/rec_plot_short_out")[2]);
  EXPECT_EQ(svg.find("near the top of the bump"), std::string::npos);
  EXPECT_NE(svg.find("the run never reached the top of the bump"), std::string::npos);
}

TEST(Plot, MissingOrBrokenRecordingNamesTheFile) {
  try {
    plot::make_figures(kTmp + "/no_such_recording", kTmp + "/out");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_recording/haptic.csv"), std::string::npos) << e.what();
  }
  std::filesystem::create_directories(kTmp + "/broken_rec");
  std::ofstream(kTmp + "/broken_rec/haptic.csv") << "t_s,p_H_x_mm\n0,1\n0.001,x\n";
  try {
    plot::CsvTable::load(kTmp + "/broken_rec/haptic.csv");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("haptic.csv:3"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace telemill
