// The live status line: rewritten in place on a terminal, plain lines every
// few seconds into a file (a log of a long run stays readable).

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>

#include "status_printer.hpp"

namespace telemill {
namespace {

// Drives a printer as the station does (every 250 ms up to `end_s`) and
// returns what it wrote.
std::string printed(bool terminal, double end_s) {
  std::FILE* f = std::tmpfile();
  EXPECT_NE(f, nullptr);
  if (f == nullptr) return {};
  {
    StatusPrinter p(f, terminal);
    for (int k = 0; k * 0.25 <= end_s; ++k) {
      std::string line = "[";
      line += std::to_string(k * 250);
      line += " ms] machine RUNNING";
      p.update(k * 0.25, line);
    }
    p.finish();
  }
  std::rewind(f);
  std::string out;
  for (int c = std::fgetc(f); c != EOF; c = std::fgetc(f)) out.push_back(static_cast<char>(c));
  std::fclose(f);
  return out;
}

TEST(StatusPrinter, IntoAFileAPlainLineEveryFiveSecondsAndNoCarriageReturn) {
  const std::string out = printed(false, 60.0);
  EXPECT_EQ(std::count(out.begin(), out.end(), '\r'), 0);
  // 0, 5, ..., 60 s: thirteen lines, the last one the final state.
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 13);
  EXPECT_EQ(out.rfind("[60000 ms] machine RUNNING\n"), out.size() - 27);
  EXPECT_NE(out.find("[5000 ms]"), std::string::npos);
  EXPECT_EQ(out.find("[250 ms]"), std::string::npos);
}

TEST(StatusPrinter, IntoAFileTheLastStateEndsTheLog) {
  const std::string out = printed(false, 61.0);
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 14);
  EXPECT_EQ(out.substr(out.size() - 27), "[61000 ms] machine RUNNING\n");
}

TEST(StatusPrinter, OnATerminalOneLineRewrittenInPlace) {
  const std::string out = printed(true, 60.0);
  EXPECT_EQ(std::count(out.begin(), out.end(), '\r'), 241);
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1);
  EXPECT_EQ(out.back(), '\n');
}

TEST(StatusPrinter, OnATerminalAShorterLineCoversTheLongerOne) {
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  StatusPrinter p(f, true);
  p.update(0.0, "machine RUNNING, link OK");
  p.update(0.25, "machine HOLD");
  std::rewind(f);
  char buf[128] = {};
  const std::size_t n = std::fread(buf, 1, sizeof buf - 1, f);
  std::fclose(f);
  EXPECT_EQ(std::string(buf, n), "\rmachine RUNNING, link OK\rmachine HOLD            ");
}

}  // namespace
}  // namespace telemill
