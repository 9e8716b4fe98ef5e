// The machine's part guard, per setpoint, on parts of about 10k, 100k and
// 1M triangles (not a test: the machine is shared, so it prints
// measurements and asserts nothing).
//
//   bench_guard [--cells N] [--poses N] [--tool ball|flat|bull-nose]
//
// For each part (the wavy relief of bench_mesh) and tool, on the same poses
// in the same run: the FCL guard's check of a setpoint's move
// (FclPartGuard::check_move) and the station's own swept query on it
// (MeshStencil::sweep_collides), timed alternately, with p50, p99 and max
// and the ratio of the two. The moves are those the station sends while it
// slides: the tool resting on the surface, moving sideways by up to half
// its per-period limit (the fixed contact steps of bench_mesh), extended by
// the braking the guard also checks. Then the first-point check (the
// winding count over every triangle) and the build times.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "../mesh/relief_workload.hpp"
#include "telemill/core/profile.hpp"
#include "telemill/machine_site/fcl_part_guard.hpp"
#include "telemill/mesh/mesh_stencil.hpp"

using namespace telemill;
using Clock = std::chrono::steady_clock;

namespace {

struct Stats {
  double p50_us, p99_us, max_us;
};

Stats stats(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return {v[v.size() / 2], v[std::min(v.size() - 1, v.size() * 99 / 100)], v.back()};
}

double us_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
}

const char* name(ToolKind k) {
  return k == ToolKind::ball ? "ball" : k == ToolKind::flat ? "flat" : "bull";
}

void run_part(int cells, const MachineProfile& prof, int poses, const std::string& only) {
  const Eigen::Vector3d mid = 0.5 * (prof.envelope_min_M().v + prof.envelope_max_M().v);
  const Eigen::Vector3d base(mid.x(), mid.y(), prof.envelope_min_M().z() + 2.0);
  const auto part = bench::relief(cells, base);
  const double max_step = prof.max_speed_mm_s().x() * prof.update_period_s();
  for (const ToolShape tool : {ToolShape{ToolKind::ball, 1.5, 0.0, 30.0}, ToolShape{ToolKind::flat, 1.5, 0.0, 30.0},
                               ToolShape{ToolKind::bull_nose, 1.5, 0.5, 30.0}}) {
    if (!only.empty() && only != name(tool.kind) && !(only == "bull-nose" && tool.kind == ToolKind::bull_nose)) {
      continue;
    }
    auto t0 = Clock::now();
    const mesh::MeshStencil station({part}, tool, base.z(), "relief");
    const double station_build_s = us_since(t0) * 1e-6;
    t0 = Clock::now();
    machine_site::FclPartGuard guard({part}, tool, base.z(), "relief");
    const double guard_build_s = us_since(t0) * 1e-6;

    std::mt19937 rng(11);
    std::vector<double> guard_us, station_us;
    int guard_refused = 0, station_refused = 0;
    for (int k = 0; k < poses; ++k) {
      const bench::FixedStep f = bench::draw_fixed_step(station, base, max_step, rng);
      const MachinePoint a = f.start.p_M;
      // The step and the braking after it, on one line (about 1.5 steps at
      // half the speed limit on this profile).
      const MachinePoint b(Eigen::Vector3d(a.v + 1.5 * f.start.step_M.v));
      // Alternate which goes first, so neither always finds the caches warm.
      bool g = false, s = false;
      if (k % 2 == 0) {
        auto s0 = Clock::now();
        g = guard.check_move(a, b).enters();
        guard_us.push_back(us_since(s0));
        s0 = Clock::now();
        s = station.sweep_collides(a, b);
        station_us.push_back(us_since(s0));
      } else {
        auto s0 = Clock::now();
        s = station.sweep_collides(a, b);
        station_us.push_back(us_since(s0));
        s0 = Clock::now();
        g = guard.check_move(a, b).enters();
        guard_us.push_back(us_since(s0));
      }
      guard_refused += g;
      station_refused += s;
    }
    const double leaves_per = static_cast<double>(guard.leaf_tests()) / poses;
    const double gjk_per = static_cast<double>(guard.gjk_runs()) / poses;
    std::vector<double> point_us;
    std::mt19937 prng(13);
    for (int k = 0; k < 50; ++k) {
      const bench::FixedStep f = bench::draw_fixed_step(station, base, max_step, prng);
      const auto s0 = Clock::now();
      (void)guard.check_point(MachinePoint(Eigen::Vector3d(f.start.p_M.v + Eigen::Vector3d(0, 0, 0.5))));
      point_us.push_back(us_since(s0));
    }
    const Stats gs = stats(guard_us), ss = stats(station_us), ps = stats(point_us);
    std::printf(
        "%9zu triangles  %-4s  guard check_move: p50 %7.1f us  p99 %7.1f us  max %8.1f us | station sweep: p50 %7.1f "
        "us  p99 %7.1f us  max %8.1f us | guard/station p50 %.2f, p99 %.2f | refused: guard %d, station %d of %d | "
        "per check: %.0f triangles past the boxes, %.0f GJK runs\n",
        part.size(), name(tool.kind), gs.p50_us, gs.p99_us, gs.max_us, ss.p50_us, ss.p99_us, ss.max_us,
        gs.p50_us / ss.p50_us, gs.p99_us / ss.p99_us, guard_refused, station_refused, poses, leaves_per, gjk_per);
    std::printf(
        "%9s            %-4s  guard check_point (first point, winding count): p50 %8.1f us  max %8.1f us; build: "
        "guard %.2f s, station %.2f s; resolution %.4f mm; GJK failures %llu\n",
        "", name(tool.kind), ps.p50_us, ps.max_us, guard_build_s, station_build_s, guard.resolution_mm(),
        static_cast<unsigned long long>(guard.gjk_failures()));
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> parts{50, 158, 500};
  int poses = 2000;
  std::string tool;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--cells" && i + 1 < argc) {
      parts = {std::atoi(argv[++i])};
    } else if (a == "--poses" && i + 1 < argc) {
      poses = std::atoi(argv[++i]);
      if (poses < 10 || poses > 1000000) {
        std::fprintf(stderr, "bench_guard: --poses must be in [10, 1000000], got %s\n", argv[i]);
        return 2;
      }
    } else if (a == "--tool" && i + 1 < argc) {
      tool = argv[++i];
    } else {
      std::fprintf(stderr,
                   "usage: bench_guard [--cells N (relief N x N x 4 triangles)] [--poses N] "
                   "[--tool ball|flat|bull-nose]\n");
      return 2;
    }
  }
  const MachineProfile prof = machine_profile_by_name("hobby-router");
  std::printf("bench_guard: profile %s, relief 50 x 50 mm, %d sliding moves per part and tool\n", prof.name.c_str(),
              poses);
  for (int cells : parts) run_part(cells, prof, poses, tool);
  return 0;
}
