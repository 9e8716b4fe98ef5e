// Property tests (label "slow"): at least 100,000 random haptic trajectories
// per scene and per profile through the analysis step. Every produced point
// and every straight move between consecutive points is checked with the
// independent oracle (never inside the stencil), against the envelope, and
// against the per-axis |Δp| <= v_max T and |Δ²p| <= a_max T² bounds.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>

#include "draw.hpp"
#include "oracle.hpp"
#include "telemill/core/analysis.hpp"
#include "telemill/core/scenes.hpp"
#include "telemill/core/speed_limit.hpp"

namespace telemill {
namespace {

constexpr double kTol = 1e-9;  // mm: numerical tolerance of the geometric checks

int trajectories() {
  if (const char* e = std::getenv("TELEMILL_PROPERTY_TRAJECTORIES")) return std::max(1, std::atoi(e));
  return 100000;
}

struct Case {
  std::string profile;
  std::string scene;
};

class CoreProperty : public ::testing::TestWithParam<Case> {};

Eigen::Vector3d focus(const AnalyticSceneInfo& s, const MachineProfile& p) {
  Eigen::Vector3d c = 0.5 * (p.envelope_min_M().v + p.envelope_max_M().v);
  c.z() = s.plane_z_mm - 1.0;  // the plane alone: aim the haptic point into it
  if (s.has_sphere) c = s.sphere_centre_M.v;
  if (s.has_wall) c = 0.5 * (s.wall_min_M.v + s.wall_max_M.v);
  return c;
}

TEST_P(CoreProperty, NeverInsideNeverOutsideNeverOverLimits) {
  const MachineProfile profile = machine_profile_by_name(GetParam().profile);
  const AnalyticSceneInfo info = analytic_scene_info(GetParam().scene, profile);
  const auto stencil = make_analytic_scene(info);
  const VirtualToolModel sliding(profile, stencil, ContactModel::sliding);
  const VirtualToolModel sticking(profile, stencil, ContactModel::sticking);
  const double T = profile.update_period_s();
  const Eigen::Vector3d vT = profile.max_speed_mm_s() * T;
  const Eigen::Vector3d aT2 = profile.max_accel_mm_s2() * T * T;
  const Eigen::Vector3d lo = profile.envelope_min_M().v, hi = profile.envelope_max_M().v;
  const Eigen::Vector3d centre = focus(info, profile);
  const double reach = info.has_sphere ? info.sphere_radius_mm + 3.0 * info.tool.radius_mm : 3.0;
  const double vmax = profile.max_speed_mm_s().maxCoeff();
  const double brake_len = vmax * vmax / (2.0 * profile.max_accel_mm_s2().minCoeff());

  std::mt19937_64 rng(0x5eed0000u + std::hash<std::string>{}(GetParam().profile + GetParam().scene) % 1000);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> n01(0.0, 1.0);
  auto gauss3 = [&] { return testing::draw3(n01, rng); };

  const int N = trajectories();
  constexpr int kSteps = 12;
  const double shell = std::max(kSteps * vT.maxCoeff(), 0.5);
  long steps = 0, contacts = 0, braking = 0, moving_starts = 0, brake_outs = 0;
  for (int traj = 0; traj < N; ++traj) {
    const VirtualToolModel& model = (traj % 2 == 0) ? sliding : sticking;
    // Start: a free point near the obstacle, at rest or (when the state
    // allows it) already moving.
    VirtualTool vt;
    // Within about one trajectory's travel of the obstacle's surface, so
    // that most trajectories can reach it.
    for (int tries = 0;; ++tries) {
      vt.p_M = MachinePoint(Eigen::Vector3d((centre + gauss3() * (reach + brake_len * 0.5)).cwiseMax(lo).cwiseMin(hi)));
      const double c = test::clearance(info, vt.p_M.v);
      if (c >= 0.0 && (c <= shell || tries > 200)) break;
    }
    if (traj % 3 == 0) {
      const Eigen::Vector3d s = gauss3().cwiseProduct(vT) * u01(rng);
      VirtualTool moving = vt;
      moving.step_M = MachineVec(Eigen::Vector3d(s.cwiseMax(-vT).cwiseMin(vT)));
      if (model.check_state(moving, T) == Status::ok) {
        vt = moving;
        ++moving_starts;
      }
    }
    // The haptic point: from near the tool, at a speed from a tenth of the
    // machine's to a thousand times it, wandering, sometimes jumping.
    Eigen::Vector3d h = vt.p_M.v + gauss3() * reach * 0.3;
    const double speed = vmax * std::pow(10.0, -1.0 + 4.0 * u01(rng));
    Eigen::Vector3d vel = (centre - h + gauss3() * reach * 0.5).normalized() * speed;
    const bool jumpy = traj % 7 == 0;
    for (int k = 0; k < kSteps; ++k) {
      h += vel * T + gauss3() * speed * T * 0.2;
      if (jumpy && u01(rng) < 0.2) h = centre + gauss3() * reach;
      const Eigen::Vector3d p0 = vt.p_M.v;
      const Eigen::Vector3d s0 = vt.step_M.v;
      ASSERT_EQ(model.step(MachinePoint(h), T, vt), Status::ok);
      const Eigen::Vector3d p1 = vt.p_M.v;
      const Eigen::Vector3d s1 = p1 - p0;
      ++steps;
      contacts += vt.has(kCollision);
      braking += vt.has(kBraking);
      ASSERT_GE(test::clearance(info, p1), -kTol) << "traj " << traj << " step " << k << " p " << p1.transpose();
      ASSERT_TRUE((p1.array() >= lo.array() - kTol).all() && (p1.array() <= hi.array() + kTol).all())
          << "outside envelope: traj " << traj << " p " << p1.transpose();
      for (int i = 0; i < 3; ++i) {
        ASSERT_LE(std::abs(s1[i]), vT[i] * (1 + kLimitCheckRelTol) + 1e-15) << "speed: traj " << traj;
        ASSERT_LE(std::abs(s1[i] - s0[i]), aT2[i] * (1 + kLimitCheckRelTol) + 1e-15) << "accel: traj " << traj;
      }
      if (s1.norm() > 0.0) {
        ASSERT_GE(test::sweep_clearance(info, p0, p1, 8), -kTol)
            << "swept move enters the stencil: traj " << traj << " " << p0.transpose() << " -> " << p1.transpose();
      }
    }
    // The braking invariant, checked directly: wherever the trajectory
    // ended, direction-preserving braking (what the machine does on a hold)
    // stops the tool within the limits without entering the stencil or
    // leaving the envelope.
    if (traj % 4 == 0) {
      Eigen::Vector3d p = vt.p_M.v, s = vt.step_M.v;
      for (int k = 0; k < 1000 && s.norm() > 0.0; ++k) {
        const Eigen::Vector3d next = brake_step(s, aT2);
        const Eigen::Vector3d q = p + next;
        for (int i = 0; i < 3; ++i) {
          ASSERT_LE(std::abs(next[i] - s[i]), aT2[i] * (1 + kLimitCheckRelTol) + 1e-15);
        }
        ASSERT_GE(test::sweep_clearance(info, p, q, 8), -kTol) << "braking enters the stencil: traj " << traj;
        ASSERT_TRUE((q.array() >= lo.array() - kTol).all() && (q.array() <= hi.array() + kTol).all())
            << "braking leaves the envelope: traj " << traj;
        p = q;
        s = next;
      }
      ASSERT_EQ(s.norm(), 0.0);
      ++brake_outs;
    }
  }
  RecordProperty("trajectories", N);
  RecordProperty("brake_outs", static_cast<int>(brake_outs));
  RecordProperty("steps", static_cast<int>(steps));
  std::printf("%s/%s: %d trajectories, %ld steps, %ld in contact, %ld braking, %ld moving starts\n",
              GetParam().profile.c_str(), GetParam().scene.c_str(), N, steps, contacts, braking, moving_starts);
  if (info.has_sphere || info.has_wall || info.name == "plane") {
    EXPECT_GT(contacts, steps / 50);  // the trajectories really do meet the obstacle
  }
}

std::vector<Case> cases() {
  std::vector<Case> v;
  for (const char* p : {"sherline-2001", "hobby-router"}) {
    for (const auto& s : analytic_scene_names()) v.push_back({p, s});
  }
  return v;
}

std::string case_name(const ::testing::TestParamInfo<Case>& i) {
  std::string n = i.param.profile + "_" + i.param.scene;
  for (auto& ch : n) {
    if (ch == '-') ch = '_';
  }
  return n;
}

INSTANTIATE_TEST_SUITE_P(Scenes, CoreProperty, ::testing::ValuesIn(cases()), case_name);

// The 0.2 mm wall, approached from one side at every haptic speed up to
// ten thousand times the machine's, low enough that passing it means going
// through it: the tool never reaches the far side and no move crosses it.
TEST(CorePropertyWall, ThinWallNeverPassedAtAnySpeed) {
  for (const char* prof : {"sherline-2001", "hobby-router"}) {
    const MachineProfile profile = machine_profile_by_name(prof);
    const AnalyticSceneInfo info = analytic_scene_info("thin-wall", profile);
    const auto stencil = make_analytic_scene(info);
    const double T = profile.update_period_s();
    const double xm = 0.5 * (info.wall_min_M.x() + info.wall_max_M.x());
    const double ylo = info.wall_min_M.y() + 1.0, yhi = info.wall_max_M.y() - 1.0;
    const double zlo = info.plane_z_mm, ztop = info.wall_max_M.z() - 1.0;
    const double vmax = profile.max_speed_mm_s().maxCoeff();
    std::mt19937_64 rng(77);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    const int N = std::max(1, trajectories() / 5);
    for (int traj = 0; traj < N; ++traj) {
      const VirtualToolModel model(profile, stencil, traj % 2 ? ContactModel::sticking : ContactModel::sliding);
      const double side = traj % 4 < 2 ? -1.0 : 1.0;
      VirtualTool vt;
      const Eigen::Vector3d r = testing::draw3(u01, rng);
      vt.p_M = MachinePoint(xm + side * (0.2 + 4.0 * r.x()), ylo + (yhi - ylo) * r.y(), zlo + (ztop - zlo) * r.z());
      const double speed = vmax * std::pow(10.0, 4.0 * u01(rng));
      Eigen::Vector3d h = vt.p_M.v;
      // draw2 returns its first draw in y(): the z component here, as in the gcc runs.
      const Eigen::Vector2d yz = testing::draw2(u01, rng);
      const Eigen::Vector3d dir(-side, (yz.x() - 0.5) * 0.3, (yz.y() - 0.5) * 0.3);
      for (int k = 0; k < 40; ++k) {
        h += dir.normalized() * speed * T;
        h.z() = std::min(h.z(), ztop);
        h.y() = std::clamp(h.y(), ylo, yhi);
        const Eigen::Vector3d p0 = vt.p_M.v;
        ASSERT_EQ(model.step(MachinePoint(h), T, vt), Status::ok);
        ASSERT_GT(side * (vt.p_M.x() - xm), 0.0) << prof << " traj " << traj << " step " << k;
        ASSERT_GE(test::sweep_clearance(info, p0, vt.p_M.v, 8), -kTol) << prof << " traj " << traj;
      }
    }
    RecordProperty(std::string("wall_trajectories_") + prof, N);
  }
}

}  // namespace
}  // namespace telemill
