// Benchmarks of the cycle code of the core: one analysis step on every
// analytic scene and machine profile, and the coupling force.
//
// The analysis benchmarks replay a recorded haptic path that sweeps across
// the obstacle and presses into it, so contact, sliding and braking are all
// exercised, not just free motion. The "Latency" variants time each call
// separately and report p50/p90/p99 as counters (each sample includes the
// cost of reading the clock, about 20 ns).

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "telemill/core/analysis.hpp"
#include "telemill/core/coupling.hpp"
#include "telemill/core/scenes.hpp"

namespace telemill {
namespace {

const char* kProfiles[] = {"sherline-2001", "hobby-router"};

struct Rig {
  MachineProfile profile;
  AnalyticSceneInfo info;
  std::unique_ptr<VirtualToolModel> model;
  std::vector<MachinePoint> path;
  VirtualTool start;
};

// The haptic path: back and forth across the obstacle at twice the
// machine's top speed, low enough to press into it, with a lateral wobble.
Rig make_rig(const std::string& profile_name, const std::string& scene, ContactModel cm) {
  Rig r;
  r.profile = machine_profile_by_name(profile_name);
  r.info = analytic_scene_info(scene, r.profile);
  r.model = std::make_unique<VirtualToolModel>(r.profile, make_analytic_scene(r.info), cm);
  const Eigen::Vector3d lo = r.profile.envelope_min_M().v, hi = r.profile.envelope_max_M().v;
  Eigen::Vector3d c = 0.5 * (lo + hi);
  double half = 0.3 * (hi.x() - lo.x());
  double z_press = r.info.plane_z_mm - 0.5;
  if (r.info.has_sphere) {
    c = r.info.sphere_centre_M.v;
    half = r.info.sphere_radius_mm * 1.6;
    z_press = c.z() + 0.3 * r.info.sphere_radius_mm;
  }
  if (r.info.has_wall) {
    c = 0.5 * (r.info.wall_min_M.v + r.info.wall_max_M.v);
    half = 3.0;
    z_press = c.z();
  }
  const double T = r.profile.update_period_s();
  const double v = 2.0 * r.profile.axis[0].max_speed_mm_s;
  const int n = 8192;
  double x = c.x() - half, dir = 1.0;
  for (int i = 0; i < n; ++i) {
    x += dir * v * T;
    if (x > c.x() + half || x < c.x() - half) dir = -dir;
    const double y = c.y() + 0.2 * half * std::sin(2.0 * std::numbers::pi * i / 400.0);
    r.path.emplace_back(x, y, z_press);
  }
  r.start.p_M = MachinePoint(c.x() - half, c.y(), std::min(hi.z() - 1.0, z_press + 8.0));
  if (r.info.has_wall) r.start.p_M = MachinePoint(c.x() - half, c.y(), z_press);
  return r;
}

void BM_AnalysisStep(benchmark::State& state, const char* profile, const char* scene) {
  Rig r = make_rig(profile, scene, ContactModel::sliding);
  VirtualTool vt = r.start;
  const double T = r.profile.update_period_s();
  std::size_t i = 0;
  long contact = 0;
  for (auto _ : state) {
    const Status s = r.model->step(r.path[i], T, vt);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(vt);
    contact += (vt.flags & (kCollision | kBraking)) != 0;
    if (++i == r.path.size()) i = 0;
  }
  state.counters["contact_frac"] = benchmark::Counter(
      static_cast<double>(contact) / static_cast<double>(std::max<std::int64_t>(1, state.iterations())));
}

void BM_AnalysisStepLatency(benchmark::State& state, const char* profile, const char* scene) {
  Rig r = make_rig(profile, scene, ContactModel::sliding);
  VirtualTool vt = r.start;
  const double T = r.profile.update_period_s();
  std::vector<double> ns;
  ns.reserve(1 << 20);
  std::size_t i = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const Status s = r.model->step(r.path[i], T, vt);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(s);
    if (ns.size() < ns.capacity()) ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
    if (++i == r.path.size()) i = 0;
  }
  std::sort(ns.begin(), ns.end());
  auto pct = [&](double q) {
    return ns.empty() ? 0.0 : ns[static_cast<std::size_t>(q * static_cast<double>(ns.size() - 1))];
  };
  state.counters["p50_ns"] = pct(0.50);
  state.counters["p90_ns"] = pct(0.90);
  state.counters["p99_ns"] = pct(0.99);
  state.counters["max_ns"] = ns.empty() ? 0.0 : ns.back();
}

void BM_CouplingForce(benchmark::State& state) {
  const CouplingGains g = make_coupling_gains(device_profile_by_name("falcon"));
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-20.0, 20.0);
  std::vector<HapticPoint> grip, tool;
  std::vector<HapticVec> vel;
  for (int k = 0; k < 1024; ++k) {
    grip.emplace_back(u(rng), u(rng), u(rng));
    tool.emplace_back(u(rng) * 0.1, u(rng) * 0.1, u(rng) * 0.1);
    vel.emplace_back(u(rng), u(rng), u(rng));
  }
  std::size_t i = 0;
  for (auto _ : state) {
    CouplingOutput out;
    const Status s = coupling_force(g, grip[i], vel[i], tool[i], HapticVec(), out);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(out);
    i = (i + 1) & 1023;
  }
}

void register_all() {
  for (const char* p : kProfiles) {
    for (const char* s : {"plane", "bump-ball", "bump-flat", "thin-wall"}) {
      benchmark::RegisterBenchmark((std::string("AnalysisStep/") + p + "/" + s).c_str(), BM_AnalysisStep, p, s)
          ->Repetitions(5)
          ->ReportAggregatesOnly(true);
      benchmark::RegisterBenchmark((std::string("AnalysisStepLatency/") + p + "/" + s).c_str(), BM_AnalysisStepLatency,
                                   p, s)
          ->Iterations(200000);
    }
  }
  benchmark::RegisterBenchmark("CouplingForce", BM_CouplingForce)->Repetitions(5)->ReportAggregatesOnly(true);
}

}  // namespace
}  // namespace telemill

int main(int argc, char** argv) {
  telemill::register_all();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
