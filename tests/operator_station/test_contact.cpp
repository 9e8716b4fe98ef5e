// Sticking vs sliding on the plane scan (thesis §6.2), shown with numbers.
// The operator presses 10 mm (haptic) into the plane and scans along X.
//  - following fraction: of the analysis periods in which the grip is below
//    the plane and moving along it (>= 20 % of the speed limit, in machine
//    terms), the share in which the tool is on the plane and moving too;
//  - path along the plane: XY distance the tool travels while on the plane.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "closed_loop_checks.hpp"

namespace telemill::test {
namespace {

struct ContactMetrics {
  double following_fraction{0.0};
  double path_on_plane_mm{0.0};
  double scan_length_mm{0.0};
  std::size_t violations{0};
};

ContactMetrics scan(const std::string& machine, const std::string& device, ContactModel contact) {
  RunSpec spec;
  spec.machine = machine;
  spec.device = device;
  spec.task = "plane-scan";
  spec.contact = contact;
  ContractObserver obs;
  auto run = make_run(spec, &obs);
  obs.bind(run->machine, *run->stencil);
  const double plane = run->scene.plane_z_mm;
  const double T = 1.0 / run->app->config().effective_analysis_rate_hz();
  const double v = run->machine.max_speed_mm_s().minCoeff();
  std::size_t pressing = 0, following = 0;
  double path = 0.0;
  bool have_prev = false;
  Xyz prev{};
  run->app->scheduler().add("contact-probe", run->app->config().effective_analysis_rate_hz(), run->app->clock().now(),
                            [&](MonoTime) {
                              const ToolSnapshot t = run->app->tool_snapshot();
                              const GripSnapshot g = run->app->grip_snapshot();
                              const double grip_z_M = g.p_H[2] / t.scale + t.offset_M[2];
                              const bool on_plane = std::abs(t.p_M[2] - plane) < 0.05;
                              double dxy = 0.0;
                              if (have_prev) dxy = std::hypot(t.p_M[0] - prev[0], t.p_M[1] - prev[1]);
                              if (on_plane) path += dxy;
                              const double grip_v_M = std::hypot(g.v_H[0], g.v_H[1]) / t.scale;
                              if (grip_z_M < plane && grip_v_M > 0.2 * v) {
                                ++pressing;
                                if (on_plane && dxy > 0.2 * v * T) ++following;
                              }
                              prev = t.p_M;
                              have_prev = true;
                            });
  run->run();
  ContactMetrics m;
  m.following_fraction = pressing == 0 ? 0.0 : static_cast<double>(following) / static_cast<double>(pressing);
  m.path_on_plane_mm = path;
  // The scan goes out and back along X.
  double x_lo = 1e9, x_hi = -1e9;
  for (const auto& w : run->task.waypoints) {
    if (w.p_M.z() < plane) {
      x_lo = std::min(x_lo, w.p_M.x());
      x_hi = std::max(x_hi, w.p_M.x());
    }
  }
  m.scan_length_mm = 2.0 * (x_hi - x_lo);
  m.violations = obs.violations();
  std::printf("[ contact ] %s %s: following %.1f %% of the scanning time, path on plane %.2f of %.2f mm\n",
              machine.c_str(), contact == ContactModel::sliding ? "sliding " : "sticking", 100 * m.following_fraction,
              m.path_on_plane_mm, m.scan_length_mm);
  return m;
}

TEST(StickingVsSliding, SlidingFollowsThePlaneStickingDoesNot) {
  const std::pair<const char*, const char*> rigs[] = {{"sherline-2001", "suzuki-2001"},
                                                      {"hobby-router", "phantom-desktop"}};
  for (const auto& [m, d] : rigs) {
    const ContactMetrics slide = scan(m, d, ContactModel::sliding);
    const ContactMetrics stick = scan(m, d, ContactModel::sticking);
    EXPECT_EQ(slide.violations, 0u);
    EXPECT_EQ(stick.violations, 0u);
    // Sliding: the tool follows the plane for most of the time the operator presses.
    EXPECT_GT(slide.following_fraction, 0.85) << m;
    EXPECT_GT(slide.path_on_plane_mm, 0.8 * slide.scan_length_mm) << m;
    // Sticking: the tool is caught where it first touched.
    EXPECT_LT(stick.following_fraction, 0.1) << m;
    EXPECT_LT(stick.path_on_plane_mm, 0.2 * stick.scan_length_mm) << m;
  }
}

}  // namespace
}  // namespace telemill::test
