// Percentile harness (not a test: it prints measurements and asserts
// nothing) for the parts of the stencil's tuning that change no answer,
// only the cost (StencilTuning): one part off against all on, in one
// process.
//
//   bench_mesh_options OPTION [--tool ball|flat] [--cells N] [--rounds R] [--rate-hz F]
//
// OPTION is one of plane_culls, local_sets, warm_directions, recent_hits,
// near_lifts. The machines this runs on are shared, and their speed drifts
// by half over minutes, more than most of these parts change: two runs of
// bench_mesh, one per build, compare spells, not code. So both stencils are
// built here, on the 1M-triangle relief of bench_mesh, and the same 1500
// fixed contact steps (as bench_mesh draws them) are timed in alternating
// blocks, R of each, the order swapped every round. It prints each side's
// median and p99 over all its steps, and over each step's best of R (the
// least disturbed time a step takes), and the ratio on/off of each step's
// best: its median, and its median over the slowest 2% of steps with the
// option off (where the p99 comes from). It checks that both sides gave
// the same answers, bit for bit. Its times run above bench_mesh's (it keeps
// two copies of the part's index in memory): compare its ratios, not its
// times, with other runs.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "relief_workload.hpp"
#include "stencil_tuning.hpp"
#include "telemill/core/analysis.hpp"
#include "telemill/core/profile.hpp"
#include "telemill/mesh/mesh_stencil.hpp"
#include "telemill/mesh/shapes.hpp"

using namespace telemill;
namespace tmm = telemill::mesh;
using Clock = std::chrono::steady_clock;

namespace {

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1))];
}

bool switch_off(const std::string& name, tmm::StencilTuning& o) {
  if (name == "plane_culls") {
    o.plane_culls = false;
  } else if (name == "local_sets") {
    o.local_sets = false;
  } else if (name == "warm_directions") {
    o.warm_directions = false;
  } else if (name == "recent_hits") {
    o.recent_hits = false;
  } else if (name == "near_lifts") {
    o.near_lifts = false;
  } else {
    return false;
  }
  return true;
}

// bench_mesh's fixed contact steps, all drawn first: both stencils time
// the same inputs.
std::vector<bench::FixedStep> fixed_steps(const tmm::MeshStencil& s, const Eigen::Vector3d& base, double max_step_mm) {
  std::mt19937 rng(11);
  std::vector<bench::FixedStep> steps;
  for (int k = 0; k < 1500; ++k) steps.push_back(bench::draw_fixed_step(s, base, max_step_mm, rng));
  return steps;
}

// The whole of `text` as a finite number in [lo, hi], or false.
bool number_in(const char* text, double lo, double hi, double& out) {
  char* end = nullptr;
  out = std::strtod(text, &end);
  return end != text && *end == '\0' && std::isfinite(out) && out >= lo && out <= hi;
}

int usage() {
  std::fprintf(stderr,
               "usage: bench_mesh_options plane_culls|local_sets|warm_directions|recent_hits|near_lifts "
               "[--tool ball|flat] [--cells N] [--rounds R] [--rate-hz F]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage();
  const std::string option = argv[1];
  tmm::StencilTuning off;
  if (!switch_off(option, off)) {
    std::fprintf(stderr, "bench_mesh_options: '%s' is not an option that changes no answer\n", option.c_str());
    return usage();
  }
  std::string tool_name = "ball";
  int cells = 500, rounds = 12;
  double rate_hz = 1000.0;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--tool" && i + 1 < argc) {
      tool_name = argv[++i];
      if (tool_name != "ball" && tool_name != "flat") {
        std::fprintf(stderr, "bench_mesh_options: bad value '%s' for --tool\n", tool_name.c_str());
        return usage();
      }
    } else if ((a == "--cells" || a == "--rounds" || a == "--rate-hz") && i + 1 < argc) {
      const char* text = argv[++i];
      double v = 0.0;
      const bool ok = a == "--cells"    ? number_in(text, 10, 2000, v) && v == std::floor(v)
                      : a == "--rounds" ? number_in(text, 1, 1000, v) && v == std::floor(v)
                                        : number_in(text, 1e-3, 1e5, v);
      if (!ok) {
        std::fprintf(stderr, "bench_mesh_options: bad value '%s' for %s\n", text, a.c_str());
        return usage();
      }
      if (a == "--cells") cells = static_cast<int>(v);
      if (a == "--rounds") rounds = static_cast<int>(v);
      if (a == "--rate-hz") rate_hz = v;
    } else {
      std::fprintf(stderr, "bench_mesh_options: unexpected argument '%s'\n", a.c_str());
      return usage();
    }
  }
  const MachineProfile prof = machine_profile_by_name("hobby-router");
  const double period_s = 1.0 / rate_hz;
  const Eigen::Vector3d mid = 0.5 * (prof.envelope_min_M().v + prof.envelope_max_M().v);
  const Eigen::Vector3d base(mid.x(), mid.y(), prof.envelope_min_M().z() + 2.0);
  const auto mesh = bench::relief(cells, base);
  const ToolShape tool{tool_name == "ball" ? ToolKind::ball : ToolKind::flat, 1.5, 0.0, 30.0};
  const std::vector<tmm::TriangleMesh> bodies{mesh};
  const auto without =
      std::shared_ptr<const tmm::MeshStencil>(tmm::make_tuned_stencil(bodies, tool, base.z(), "relief", off));
  const auto with = std::make_shared<tmm::MeshStencil>(bodies, tool, base.z(), "relief");
  const VirtualToolModel model_off(prof, without, ContactModel::sliding), model_on(prof, with, ContactModel::sliding);
  const std::vector<bench::FixedStep> steps = fixed_steps(*with, base, prof.max_speed_mm_s().x() * period_s);
  const std::size_t n = steps.size();

  std::vector<double> all_off, all_on, best_off(n, 1e300), best_on(n, 1e300);
  all_off.reserve(n * static_cast<std::size_t>(rounds));
  all_on.reserve(n * static_cast<std::size_t>(rounds));
  std::vector<MachinePoint> answer_off(n), answer_on(n);
  int differ = 0;
  for (int round = 0; round < rounds; ++round) {
    for (int half = 0; half < 2; ++half) {
      const bool on = (half == 0) == (round % 2 == 1);
      const VirtualToolModel& model = on ? model_on : model_off;
      for (std::size_t k = 0; k < n; ++k) {
        VirtualTool vt = steps[k].start;
        const auto s0 = Clock::now();
        const Status st = model.step(steps[k].target, period_s, vt);
        const double us = std::chrono::duration<double, std::micro>(Clock::now() - s0).count();
        if (st != Status::ok) {
          std::printf("step %zu failed: %s\n", k, std::string(to_string(st)).c_str());
          return 1;
        }
        (on ? all_on : all_off).push_back(us);
        double& best = (on ? best_on : best_off)[k];
        best = std::min(best, us);
        (on ? answer_on : answer_off)[k] = vt.p_M;
      }
    }
    for (std::size_t k = 0; k < n; ++k) differ += answer_on[k].v != answer_off[k].v;
  }
  std::vector<double> ratio(n);
  for (std::size_t k = 0; k < n; ++k) ratio[k] = best_on[k] / best_off[k];
  std::vector<std::size_t> slowest(n);
  for (std::size_t k = 0; k < n; ++k) slowest[k] = k;
  std::sort(slowest.begin(), slowest.end(), [&](std::size_t a, std::size_t b) { return best_off[a] > best_off[b]; });
  std::vector<double> tail;
  for (std::size_t i = 0; i < std::max<std::size_t>(1, n / 50); ++i) tail.push_back(ratio[slowest[i]]);

  std::printf(
      "bench_mesh_options: %s off against all on; %s end mill, relief of %zu triangles, %.0f Hz, %zu fixed "
      "contact steps, %d alternating rounds\n",
      option.c_str(), tool_name.c_str(), mesh.size(), rate_hz, n, rounds);
  std::printf("  all steps:        off median %7.1f us  p99 %7.1f us   on median %7.1f us  p99 %7.1f us\n",
              percentile(all_off, 0.5), percentile(all_off, 0.99), percentile(all_on, 0.5), percentile(all_on, 0.99));
  std::printf("  best of %3d:      off median %7.1f us  p99 %7.1f us   on median %7.1f us  p99 %7.1f us\n", rounds,
              percentile(best_off, 0.5), percentile(best_off, 0.99), percentile(best_on, 0.5),
              percentile(best_on, 0.99));
  std::printf("  ratio on/off of each step's best: median %.3f (p10 %.3f, p90 %.3f); over the slowest 2%% off: %.3f\n",
              percentile(ratio, 0.5), percentile(ratio, 0.1), percentile(ratio, 0.9), percentile(tail, 0.5));
  std::printf("  answers that differ between on and off: %d of %zu\n", differ, n * static_cast<std::size_t>(rounds));
  return 0;
}
