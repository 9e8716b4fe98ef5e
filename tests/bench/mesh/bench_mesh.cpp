// Percentile harness (not a test: the machine is shared, so it prints
// measurements and asserts nothing).
//
//   bench_mesh [--quick] [--no-fcl] [--no-load] [--cells N] [--tool ball|flat] [--rate-hz F] [--rounds R]
//
// For each part (a wavy relief of about 10k, 100k and 1M triangles) and tool
// (ball and flat end mill, 1.5 mm radius, 30 mm long):
//   - the analysis step (VirtualToolModel::step: speed-limit, decollide,
//     speed-limit, with the braking guard, at the profile's rate or at
//     --rate-hz), from fixed resting states and on a haptic trajectory that
//     wanders over and into the surface: median, p99 and max per step; for
//     the wander also how many steps left the tool where it was although the
//     hand was more than 0.5 mm away (a tool stuck on the surface makes
//     cheap steps, so a benchmark must say so);
//   - a plain FCL nearest-distance query (capsule or cylinder against the
//     same part as BVHModel<OBBRSS>) at the same tool positions;
//   - the ratio of the two medians.
// With --rounds R both workloads run R times over, the same steps each time,
// and each step's least time is reported as well: on a shared machine the
// single pass's tail holds whatever else the machine ran then, and the best
// of R what the step itself costs.
// Then the load of the 1M-triangle part from a binary STL through the scene
// loader (read, weld, validate, build the index): wall time and resident
// memory.
#include <fcl/fcl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "relief_workload.hpp"
#include "telemill/core/analysis.hpp"
#include "telemill/core/profile.hpp"
#include "telemill/mesh/scene_file.hpp"
#include "telemill/mesh/shapes.hpp"

using namespace telemill;
namespace tmm = telemill::mesh;
using Clock = std::chrono::steady_clock;

namespace {

double rss_mib(const char* key = "VmRSS:") {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key, 0) == 0) return std::stod(line.substr(std::strlen(key))) / 1024.0;
  }
  return -1.0;
}

struct Stats {
  double median_us, p99_us, max_us;
};

// A digest of every answer (FNV-1a over the bits of each position): two
// builds that print the same digest gave the same answers, bit for bit,
// so a change meant to make the analysis faster can show it changed none.
struct Digest {
  std::uint64_t h{1469598103934665603ull};
  void add(const MachinePoint& p) {
    for (int i = 0; i < 3; ++i) {
      std::uint64_t bits = 0;
      const double v = p.v[i];
      std::memcpy(&bits, &v, sizeof bits);
      for (int k = 0; k < 8; ++k) h = (h ^ ((bits >> (8 * k)) & 0xffu)) * 1099511628211ull;
    }
  }
};

Stats stats(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return {v[v.size() / 2], v[std::min(v.size() - 1, v.size() * 99 / 100)], v.back()};
}

std::shared_ptr<fcl::BVHModel<fcl::OBBRSSd>> fcl_model(const tmm::TriangleMesh& m) {
  auto model = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
  std::vector<fcl::Vector3d> v(m.vertices.begin(), m.vertices.end());
  std::vector<fcl::Triangle> t;
  t.reserve(m.triangles.size());
  for (const auto& tri : m.triangles) t.emplace_back(tri[0], tri[1], tri[2]);
  model->beginModel();
  model->addSubModel(v, t);
  model->endModel();
  return model;
}

void run_part(int cells, const MachineProfile& prof, double period_s, int steps, int rounds, bool with_fcl,
              const std::string& only_tool) {
  const Eigen::Vector3d mid = 0.5 * (prof.envelope_min_M().v + prof.envelope_max_M().v);
  const Eigen::Vector3d base(mid.x(), mid.y(), prof.envelope_min_M().z() + 2.0);
  const auto mesh = bench::relief(cells, base);
  std::shared_ptr<fcl::BVHModel<fcl::OBBRSSd>> fmodel;
  double fcl_build_s = 0.0;
  if (with_fcl) {
    const auto t0 = Clock::now();
    fmodel = fcl_model(mesh);
    fcl_build_s = std::chrono::duration<double>(Clock::now() - t0).count();
  }
  for (const ToolShape tool : {ToolShape{ToolKind::ball, 1.5, 0.0, 30.0}, ToolShape{ToolKind::flat, 1.5, 0.0, 30.0}}) {
    if (!only_tool.empty() && only_tool != (tool.kind == ToolKind::ball ? "ball" : "flat")) continue;
    const auto t0 = Clock::now();
    const auto stencil =
        std::make_shared<tmm::MeshStencil>(std::vector<tmm::TriangleMesh>{mesh}, tool, base.z(), "relief");
    const double build_s = std::chrono::duration<double>(Clock::now() - t0).count();
    const VirtualToolModel model(prof, stencil, ContactModel::sliding);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<double> step_us, wander_best_us;
    std::vector<MachinePoint> poses;
    int contacts = 0;
    int motionless = 0;
    Digest wander_digest, fixed_digest;
    // The wander takes the same path in every round (the answers do not
    // depend on what the caches hold), so with --rounds each of its steps
    // keeps its best time too.
    for (int round = 0; round < rounds; ++round) {
      VirtualTool vt;
      vt.p_M = MachinePoint(Eigen::Vector3d(base + Eigen::Vector3d(0, 0, 16)));
      std::mt19937 rng(7);
      Eigen::Vector3d haptic = vt.p_M.v, goal = haptic;
      for (int k = 0; k < steps + 200; ++k) {
        if (k % 60 == 0) goal = base + Eigen::Vector3d(-20 + 40 * u(rng), -20 + 40 * u(rng), 2.0 + 5.0 * u(rng));
        const Eigen::Vector3d d = goal - haptic;
        if (d.norm() > 1e-9) haptic += d * (std::min(d.norm(), 0.5) / d.norm());
        const Eigen::Vector3d before = vt.p_M.v;
        const auto s0 = Clock::now();
        const Status st = model.step(MachinePoint(haptic), period_s, vt);
        const double us = std::chrono::duration<double, std::micro>(Clock::now() - s0).count();
        if (st != Status::ok) {
          std::printf("  step %d failed: %s\n", k, std::string(to_string(st)).c_str());
          break;
        }
        if (k < 200) continue;  // warm-up
        const auto i = static_cast<std::size_t>(k - 200);
        if (round == 0) {
          step_us.push_back(us);
          wander_best_us.push_back(us);
          poses.push_back(vt.p_M);
          wander_digest.add(vt.p_M);
          contacts += vt.has(kCollision);
          motionless += vt.p_M.v == before && (haptic - before).norm() > 0.5;
        } else if (i < wander_best_us.size()) {
          wander_best_us[i] = std::min(wander_best_us[i], us);
        }
      }
    }
    // The same steps from fixed states: the tool resting on the surface
    // (found by bisection on collides()) at random points, moving at a
    // random speed up to the limit, the hand 0.5 mm away sideways and
    // 0.3 mm into the part. Every build of the code times the same inputs,
    // which the wandering run above cannot promise (its path depends on
    // every answer before).
    // With --rounds R the fixed steps run R times over, one after the other
    // (each step's inputs, and the walk that finds its start, made again),
    // and each step keeps its best time: what the steps cost when the shared
    // machine's other work left them alone. The first round alone is the
    // single pass the other lines report, and gives the digest.
    {
      std::vector<double> fixed_us, best_us;
      const double max_step = prof.max_speed_mm_s().x() * period_s;
      const int fixed_n = std::max(200, steps / 2);
      for (int round = 0; round < rounds; ++round) {
        std::mt19937 frng(11);
        for (int k = 0; k < fixed_n; ++k) {
          // Drawn just before it is timed: the bisection leaves the local
          // set where the step starts, as a trajectory's last step would.
          const bench::FixedStep f = bench::draw_fixed_step(*stencil, base, max_step, frng);
          VirtualTool st = f.start;
          const auto s0 = Clock::now();
          const Status st_status = model.step(f.target, period_s, st);
          const double us = std::chrono::duration<double, std::micro>(Clock::now() - s0).count();
          if (st_status != Status::ok) {
            std::printf("  fixed step %d failed: %s\n", k, std::string(to_string(st_status)).c_str());
            break;
          }
          if (round == 0) {
            fixed_us.push_back(us);
            best_us.push_back(us);
            fixed_digest.add(st.p_M);
          } else if (static_cast<std::size_t>(k) < best_us.size()) {
            best_us[static_cast<std::size_t>(k)] = std::min(best_us[static_cast<std::size_t>(k)], us);
          }
        }
      }
      const char* name = tool.kind == ToolKind::ball ? "ball" : "flat";
      const Stats f = stats(fixed_us);
      std::printf(
          "%9zu triangles  %-4s  fixed contact steps: median %8.1f us  p99 %8.1f us  max %8.1f us  (%zu steps)\n",
          mesh.size(), name, f.median_us, f.p99_us, f.max_us, fixed_us.size());
      if (rounds > 1) {
        const Stats b = stats(best_us);
        std::printf(
            "%9zu triangles  %-4s  fixed, best of %d:  median %8.1f us  p99 %8.1f us  max %8.1f us  (each step's "
            "least time in %d rounds)\n",
            mesh.size(), name, rounds, b.median_us, b.p99_us, b.max_us, rounds);
      }
    }
    const Stats s = stats(step_us);
    std::printf(
        "%9zu triangles  %-4s  wander steps:        median %8.1f us  p99 %8.1f us  max %8.1f us  (%d steps, %d in "
        "contact, %d motionless with the hand away; stencil build %.2f s)\n",
        mesh.size(), tool.kind == ToolKind::ball ? "ball" : "flat", s.median_us, s.p99_us, s.max_us,
        static_cast<int>(step_us.size()), contacts, motionless, build_s);
    if (rounds > 1) {
      const Stats b = stats(wander_best_us);
      std::printf("%9zu triangles  %-4s  wander, best of %d: median %8.1f us  p99 %8.1f us  max %8.1f us\n",
                  mesh.size(), tool.kind == ToolKind::ball ? "ball" : "flat", rounds, b.median_us, b.p99_us, b.max_us);
    }
    std::printf("%9zu triangles  %-4s  answers digest: wander %016llx  fixed %016llx\n", mesh.size(),
                tool.kind == ToolKind::ball ? "ball" : "flat", static_cast<unsigned long long>(wander_digest.h),
                static_cast<unsigned long long>(fixed_digest.h));
    if (with_fcl) {
      std::shared_ptr<fcl::CollisionGeometryd> shape;
      double lift = 0.0;
      if (tool.kind == ToolKind::ball) {
        shape = std::make_shared<fcl::Capsuled>(tool.radius_mm, tool.length_mm - tool.radius_mm);
        lift = tool.radius_mm + 0.5 * (tool.length_mm - tool.radius_mm);
      } else {
        shape = std::make_shared<fcl::Cylinderd>(tool.radius_mm, tool.length_mm);
        lift = 0.5 * tool.length_mm;
      }
      fcl::CollisionObjectd part(fmodel);
      std::vector<double> fcl_us;
      const std::size_t n = std::min<std::size_t>(poses.size(), 1000);
      for (std::size_t i = 0; i < n; ++i) {
        fcl::Transform3d tf = fcl::Transform3d::Identity();
        // Lifted 0.05 mm: a penetrating or touching pose returns -1 at once.
        tf.translation() = poses[i].v + Eigen::Vector3d(0, 0, lift + 0.05);
        fcl::CollisionObjectd t(shape, tf);
        fcl::DistanceRequestd req(true);
        req.gjk_solver_type = fcl::GST_INDEP;
        fcl::DistanceResultd res;
        const auto s0 = Clock::now();
        fcl::distance(&t, &part, req, res);
        fcl_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - s0).count());
      }
      const Stats f = stats(fcl_us);
      std::printf(
          "%9s            %-4s  FCL distance:  median %8.1f us  p99 %8.1f us  max %8.1f us  (%zu queries; "
          "FCL build %.2f s)  ratio step/FCL (medians) %.3f\n",
          "", tool.kind == ToolKind::ball ? "ball" : "flat", f.median_us, f.p99_us, f.max_us, n, fcl_build_s,
          s.median_us / f.median_us);
    }
  }
}

void load_time(const MachineProfile& prof, int cells) {
  const auto dir = std::filesystem::temp_directory_path() / ("telemill-bench-mesh-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto file = dir / "relief.stl";
  {
    const auto m = bench::relief(cells, Eigen::Vector3d::Zero());
    tmm::write_binary_stl(m, file);
  }
  const double rss0 = rss_mib();
  const auto t0 = Clock::now();
  const auto scene = tmm::load_mesh_scene(file, prof);
  const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
  const double rss1 = rss_mib();
  std::printf(
      "load + precompute of %zu triangles (binary STL %.0f MiB: read, weld, validate, place, index): %.2f s; "
      "RSS %.0f MiB -> %.0f MiB (peak %.0f MiB); index %.0f MiB\n",
      scene.stencil->bvh().triangles().size(), static_cast<double>(std::filesystem::file_size(file)) / 1048576.0, secs,
      rss0, rss1, rss_mib("VmHWM:"), static_cast<double>(scene.stencil->bvh().memory_bytes()) / 1048576.0);
  std::filesystem::remove_all(dir);
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false, with_fcl = true, with_load = true;
  double rate_hz = 0.0;
  int rounds = 1;
  std::vector<int> parts{50, 158, 500};
  std::string tool;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--quick") {
      quick = true;
    } else if (a == "--no-fcl") {
      with_fcl = false;
    } else if (a == "--no-load") {
      with_load = false;
    } else if (a == "--cells" && i + 1 < argc) {
      parts = {std::stoi(argv[++i])};
    } else if (a == "--tool" && i + 1 < argc) {
      tool = argv[++i];
    } else if (a == "--rate-hz" && i + 1 < argc) {
      rate_hz = std::stod(argv[++i]);
      if (!(rate_hz > 0.0 && rate_hz <= 100000.0)) {
        std::fprintf(stderr, "bench_mesh: --rate-hz must be in (0, 100000], got %s\n", argv[i]);
        return 2;
      }
    } else if (a == "--rounds" && i + 1 < argc) {
      const std::string v = argv[++i];
      rounds = std::atoi(v.c_str());
      if (rounds < 1 || rounds > 100 || v.find_first_not_of("0123456789") != std::string::npos) {
        std::fprintf(stderr, "bench_mesh: --rounds must be a whole number in [1, 100], got %s\n", v.c_str());
        return 2;
      }
    } else {
      std::fprintf(stderr,
                   "usage: bench_mesh [--quick] [--no-fcl] [--no-load] [--cells N (relief N x N x 4 "
                   "triangles)] [--tool ball|flat] [--rate-hz F (analysis rate; default the profile's)] "
                   "[--rounds R (fixed steps R times over, each step's best kept)]\n");
      return 2;
    }
  }
  const MachineProfile prof = machine_profile_by_name("hobby-router");
  const double period_s = rate_hz > 0.0 ? 1.0 / rate_hz : prof.update_period_s();
  std::printf("bench_mesh: profile %s (%.0f mm/s), analysis at %.0f Hz, relief 50 x 50 mm\n", prof.name.c_str(),
              prof.max_speed_mm_s().x(), 1.0 / period_s);
  if (with_load) load_time(prof, 500);
  const int steps = quick ? 500 : 3000;
  for (int cells : parts) run_part(cells, prof, period_s, steps, rounds, with_fcl, tool);
  return 0;
}
