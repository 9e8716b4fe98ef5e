// Two lock-step runs with the same seed write identical recordings, byte
// for byte; a different seed changes the random task.

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "run_setup.hpp"

namespace telemill {
namespace {

std::string slurp(const std::string& f) {
  std::ifstream in(f, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string record(const std::string& name, std::uint64_t seed, const std::string& machine, const std::string& device) {
  const std::string dir = std::string(TELEMILL_OS_TEST_TMP) + "/det_" + name;
  RunSpec spec;
  spec.machine = machine;
  spec.device = device;
  spec.task = "random";
  spec.seed = seed;
  spec.record_dir = dir;
  auto run = make_run(spec);
  run->run();
  EXPECT_EQ(run->app->recorder()->drops(), 0u);
  EXPECT_GT(run->app->recorder()->haptic_rows(), 1000u);
  return dir;
}

TEST(Determinism, SameSeedSameBytes) {
  for (const auto& [m, d] :
       {std::pair<std::string, std::string>{"sherline-2001", "suzuki-2001"}, {"hobby-router", "phantom-desktop"}}) {
    const std::string a = record(m + "_a", 42, m, d);
    const std::string b = record(m + "_b", 42, m, d);
    const std::string c = record(m + "_c", 43, m, d);
    for (const char* f : {"/haptic.csv", "/analysis.csv", "/meta.json"}) {
      const std::string fa = slurp(a + f), fb = slurp(b + f);
      ASSERT_GT(fa.size(), 100u) << f;
      EXPECT_TRUE(fa == fb) << m << f << " differs between two runs with the same seed";
    }
    EXPECT_FALSE(slurp(a + "/haptic.csv") == slurp(c + "/haptic.csv")) << "the seed changes nothing";
  }
}

}  // namespace
}  // namespace telemill
