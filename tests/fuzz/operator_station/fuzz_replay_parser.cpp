// libFuzzer target: the replay-file parser either returns a valid
// trajectory (finite, strictly increasing times, at least two samples) or
// throws ReplayError. Anything else (crash, other exception, a trajectory
// breaking its rules) is a bug.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "telemill/operator_station/replay.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const auto pts = telemill::parse_replay(text, "fuzz.csv");
    if (pts.size() < 2) std::abort();
    for (std::size_t i = 0; i < pts.size(); ++i) {
      if (!std::isfinite(pts[i].t_s) || !pts[i].p_H.all_finite()) std::abort();
      if (i > 0 && !(pts[i].t_s > pts[i - 1].t_s)) std::abort();
    }
    telemill::HandTrajectory traj(pts);  // must accept what the parser accepts
    (void)traj;
  } catch (const telemill::ReplayError&) {
  }
  return 0;
}
