// End to end with the operator side's own model: streams produced by
// telemill::VirtualToolModel (speed limit, acceleration limit, envelope) from
// a random walk of the operator's hand are accepted in full by the machine
// and followed within the proxy bound with no lost step.

#include "support.hpp"
#include "telemill/core/analysis.hpp"
#include "telemill/core/stencil.hpp"
#include "telemill/machine_site/stepper_axis.hpp"

namespace telemill::machine_site::test {
namespace {

std::vector<Setpoint> from_virtual_tool(const MachineProfile& p, const MachinePoint& start, double seconds,
                                        std::mt19937_64& rng) {
  const VirtualToolModel model(p, std::make_shared<EmptyStencil>(), ContactModel::sliding);
  VirtualTool vt;
  vt.p_M = start;
  const double t = p.update_period_s();
  const std::int64_t per = seconds_to_nanos(t).count();
  std::normal_distribution<double> step(0.0, 1.0);
  Eigen::Vector3d hand = start.v;
  std::vector<Setpoint> out;
  const auto n = static_cast<std::size_t>(seconds / t);
  for (std::size_t k = 0; k <= n; ++k) {
    if (k > 0) {
      // The hand wanders (and sometimes outside the envelope, which the
      // model must clamp); the tool chases it within the limits.
      for (int i = 0; i < 3; ++i) {
        const auto u = static_cast<std::size_t>(i);
        const double span = p.axis[u].max_mm - p.axis[u].min_mm;
        hand[i] =
            std::clamp(hand[i] + step(rng) * 0.05 * span, p.axis[u].min_mm - 0.1 * span, p.axis[u].max_mm + 0.1 * span);
      }
      if (model.step(MachinePoint(hand), t, vt) != Status::ok) ADD_FAILURE() << "model refused a step";
    }
    out.push_back(stream_setpoint(k, per, vt.p_M, 1'000'000'000));
  }
  return out;
}

void check(const MachineProfile& p, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  CoreConfig cfg;
  cfg.playout_latency_s = 0.25;
  Harness h(p, cfg);
  MachinePoint start;
  for (int i = 0; i < 3; ++i) {
    const auto u = static_cast<std::size_t>(i);
    start.v[i] = 0.5 * (p.axis[u].min_mm + p.axis[u].max_mm);
  }
  h.enable_and_home(start);
  const auto sps = from_virtual_tool(p, start, 4.0, rng);
  const auto d = deliver(sps, h.now() + seconds_to_nanos(0.7), 0.1, rng);
  const ReferencePath ref(sps, d.front().rx, 0.25);
  std::array<double, 3> bound{};
  for (std::size_t i = 0; i < 3; ++i) {
    const StepperAxisParams& a = h.sim().config().axis[i];
    const double t = p.update_period_s();
    bound[i] = (1.0 + p.axis[i].max_accel_mm_s2 * t * 1e-3 / 4.0 * a.steps_per_mm() +
                following_error_steps(a, p.axis[i].max_accel_mm_s2, t)) /
                   a.steps_per_mm() +
               a.backlash_mm;  // take-ups included: reversals are frequent here
  }
  double worst = 0.0;
  h.play(d, ref.end(), [&](MonoTime t) {
    if (h.core().state() != MachineState::running) return;
    for (int i = 0; i < 3; ++i) {
      const auto u = static_cast<std::size_t>(i);
      const double err = std::fabs(h.core().feedback().axis[u].table_mm - ref.at(t)[i]);
      worst = std::max(worst, err);
      EXPECT_LE(err, bound[u]) << p.name << " axis " << i;
    }
  });
  EXPECT_EQ(h.counters().rejected_total, 0u) << p.name;
  EXPECT_EQ(h.counters().executed, sps.size()) << p.name;
  EXPECT_EQ(h.counters().steps_lost, 0u) << p.name;
  std::printf("%s: %zu setpoints from VirtualToolModel, worst table error %.4f mm\n", p.name.c_str(), sps.size(),
              worst);
}

TEST(WithVirtualToolModel, SherlineAcceptsAndFollows) {
  check(sherline(), 11);
}
TEST(WithVirtualToolModel, RouterAcceptsAndFollows) {
  check(router(), 12);
}

}  // namespace
}  // namespace telemill::machine_site::test
