#include "telemill/mesh/mesh_stencil.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "stencil_impl.hpp"
#include "stencil_tuning.hpp"

namespace telemill::mesh {
namespace {
std::atomic<std::uint64_t> g_next_stencil_id{1};
}  // namespace

ToolModel ToolModel::from(const ToolShape& t) {
  if (!(t.radius_mm > 0.0) || !std::isfinite(t.radius_mm)) {
    throw std::invalid_argument("tool: radius_mm must be positive and finite, got " + std::to_string(t.radius_mm));
  }
  if (!(t.length_mm >= t.radius_mm) || !std::isfinite(t.length_mm)) {
    throw std::invalid_argument("tool: length_mm (cutter plus holder) must be at least the radius, got " +
                                std::to_string(t.length_mm));
  }
  ToolModel m;
  switch (t.kind) {
    case ToolKind::ball: m = ToolModel{0.0, t.radius_mm, t.length_mm, t.radius_mm}; break;
    case ToolKind::flat: m = ToolModel{t.radius_mm, 0.0, t.length_mm, 0.0}; break;
    case ToolKind::bull_nose:
      if (!(t.corner_radius_mm > 0.0) || !(t.corner_radius_mm <= t.radius_mm)) {
        throw std::invalid_argument("tool: bull-nose corner_radius_mm must be in (0, radius_mm], got " +
                                    std::to_string(t.corner_radius_mm));
      }
      m = ToolModel{t.radius_mm - t.corner_radius_mm, t.corner_radius_mm, t.length_mm, t.corner_radius_mm};
      break;
  }
  return m;
}

ToolModel ToolModel::eroded(double depth_mm) const {
  ToolModel m = *this;
  if (m.margin_mm >= depth_mm) {
    m.margin_mm -= depth_mm;
  } else {
    const double rest = depth_mm - m.margin_mm;
    m.margin_mm = 0.0;
    m.a_mm = std::max(0.0, m.a_mm - rest);
    m.z0_mm += rest;
    m.z1_mm -= rest;
  }
  return m;
}

namespace {

std::vector<Triangle> triangles_of_all(const std::vector<TriangleMesh>& bodies) {
  std::vector<Triangle> all;
  for (const auto& b : bodies) {
    auto t = triangles_of(b);
    all.insert(all.end(), t.begin(), t.end());
  }
  return all;
}

}  // namespace

StencilImpl::StencilImpl(std::vector<Triangle> triangles, const ToolModel& tool, double plane_z_mm,
                         std::string description, MeshStencilOptions options, const StencilTuning& tuning)
    : bvh_(std::move(triangles)),
      tool_(tool),
      touch_tool_(tool.eroded(kTouchMm)),
      verify_tool_(tool.eroded(0.5 * kTouchMm)),
      start_tools_{tool.eroded(1e-6), tool.eroded(1e-5)},
      plane_z_mm_(plane_z_mm),
      description_(std::move(description)),
      opt_(options),
      tune_(tuning),
      id_(g_next_stencil_id.fetch_add(1, std::memory_order_relaxed)) {
  if (!std::isfinite(plane_z_mm)) throw std::invalid_argument("stencil: tooling plane z is not finite");
  if (!(opt_.skin_mm > 0.0) || !std::isfinite(opt_.skin_mm))
    throw std::invalid_argument("stencil: skin_mm must be positive and finite, got " + std::to_string(opt_.skin_mm));
  if (opt_.max_iterations < 1 || opt_.max_iterations > 32)
    throw std::invalid_argument("stencil: max_iterations must be in [1, 32], got " +
                                std::to_string(opt_.max_iterations));
}

MeshStencil::MeshStencil(const std::vector<TriangleMesh>& bodies, const ToolShape& tool, double plane_z_mm,
                         std::string description, MeshStencilOptions options)
    : MeshStencil(triangles_of_all(bodies), ToolModel::from(tool), plane_z_mm, std::move(description), options) {}

MeshStencil::MeshStencil(std::vector<Triangle> triangles, const ToolModel& tool, double plane_z_mm,
                         std::string description, MeshStencilOptions options)
    : impl_(std::make_unique<const StencilImpl>(std::move(triangles), tool, plane_z_mm, std::move(description), options,
                                                StencilTuning{})) {}

MeshStencil::MeshStencil(std::unique_ptr<const StencilImpl> impl) : impl_(std::move(impl)) {}

MeshStencil::~MeshStencil() = default;

bool MeshStencil::collides(const MachinePoint& p_M) const noexcept {
  return impl_->collides(p_M);
}
bool MeshStencil::sweep_collides(const MachinePoint& a_M, const MachinePoint& b_M) const noexcept {
  return impl_->sweep_collides(a_M, b_M);
}
Status MeshStencil::nearest_free(const MachinePoint& from_M, const MachinePoint& target_M,
                                 MachinePoint& out_M) const noexcept {
  return impl_->nearest_free(from_M, target_M, out_M);
}
void MeshStencil::prepare_thread() const noexcept {
  (void)thread_caches();
}

std::string MeshStencil::describe() const {
  return impl_->description();
}
double MeshStencil::clearance_mm(const MachinePoint& p_M, double max_mm) const noexcept {
  return impl_->clearance_mm(p_M, max_mm);
}
bool MeshStencil::inside_solid(const Eigen::Vector3d& p) const noexcept {
  return impl_->inside_solid(p);
}
const TriangleBvh& MeshStencil::bvh() const {
  return impl_->bvh();
}
const ToolModel& MeshStencil::tool() const {
  return impl_->tool();
}
double MeshStencil::plane_z_mm() const {
  return impl_->plane_z_mm();
}
const MeshStencilOptions& MeshStencil::options() const {
  return impl_->options();
}

std::unique_ptr<MeshStencil> make_tuned_stencil(std::vector<Triangle> triangles, const ToolModel& tool,
                                                double plane_z_mm, std::string description,
                                                const StencilTuning& tuning) {
  return std::unique_ptr<MeshStencil>(new MeshStencil(std::make_unique<const StencilImpl>(
      std::move(triangles), tool, plane_z_mm, std::move(description), MeshStencilOptions{}, tuning)));
}

std::unique_ptr<MeshStencil> make_tuned_stencil(const std::vector<TriangleMesh>& bodies, const ToolShape& tool,
                                                double plane_z_mm, std::string description,
                                                const StencilTuning& tuning) {
  return make_tuned_stencil(triangles_of_all(bodies), ToolModel::from(tool), plane_z_mm, std::move(description),
                            tuning);
}

StencilImpl::NearLeaves StencilImpl::near_leaves(const Eigen::Vector3d& centre, double need_mm) const noexcept {
  constexpr NearLeaves kWholeIndex{nullptr, -1};
  LocalSet& set = thread_caches().local;
  if (!tune_.local_sets || set.busy) return kWholeIndex;
  need_mm += kLocalSlackMm;
  const Eigen::Vector3d c(set.centre[0], set.centre[1], set.centre[2]);
  if (set.owner == id_ && (centre - c).norm() + need_mm <= set.radius_mm) return {set.leaves.data(), set.count};
  if (need_mm > kLocalMaxNeedMm) return kWholeIndex;
  const double radius = std::max(kLocalRadiusMm, 2.0 * need_mm);
  const int n = bvh_.collect_leaves(StaticCull(tune_.plane_culls, core_at(tool_, centre), radius), set.leaves.data(),
                                    kLocalCapacity);
  if (n < 0) {
    set.owner = 0;
    return kWholeIndex;
  }
  set.owner = id_;
  set.centre = {centre.x(), centre.y(), centre.z()};
  set.radius_mm = radius;
  set.count = n;
  return {set.leaves.data(), set.count};
}

bool StencilImpl::surface_hit(const Eigen::Vector3d& p, const ToolModel& tool) const noexcept {
  const ToolCore core = core_at(tool, p);
  const double below = kContactEpsMm;
  const StaticCull cull(tune_.plane_culls, core, below);
  auto leaf = [&](const Triangle& t) {
    return !box_far(core, lo_of(t), hi_of(t), below) && !cull.planes.triangle_far(t, bvh_.plane_of(t)) &&
           closer_than(core, hull_of(t), below, t);
  };
  return walk(p, below, cull, leaf);
}

bool StencilImpl::inside_solid(const Eigen::Vector3d& p) const noexcept {
  // Winding number along a ray: +1 leaving through an outward face, -1
  // entering. Overlapping solids add up, so any non-zero count is inside.
  // Generic directions make grazing an edge or a vertex practically
  // impossible; two rays must agree, a third decides otherwise.
  static constexpr std::array<std::array<double, 3>, 3> kDirs{{{0.2718281828, 0.3141592653, 0.9093372826},
                                                               {-0.5772156649, 0.1414213562, 0.8041138063},
                                                               {0.6931471806, -0.6180339887, -0.3708203932}}};
  auto winding = [&](const Eigen::Vector3d& dir) {
    const Eigen::Vector3d inv = dir.cwiseInverse();
    int w = 0;
    bvh_.visit(
        [&](const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
          double t0 = 0.0, t1 = std::numeric_limits<double>::infinity();
          for (int i = 0; i < 3; ++i) {
            double ta = (lo[i] - p[i]) * inv[i];
            double tb = (hi[i] - p[i]) * inv[i];
            if (ta > tb) std::swap(ta, tb);
            t0 = std::max(t0, ta);
            t1 = std::min(t1, tb);
          }
          return t0 > t1;
        },
        [&](const Triangle& t) {
          const Eigen::Vector3d e1 = t.b - t.a, e2 = t.c - t.a;
          const Eigen::Vector3d pv = dir.cross(e2);
          const double det = e1.dot(pv);
          if (std::abs(det) < 1e-300) return false;
          const Eigen::Vector3d tv = p - t.a;
          const double u = tv.dot(pv) / det;
          if (u < 0.0 || u > 1.0) return false;
          const Eigen::Vector3d qv = tv.cross(e1);
          const double v = dir.dot(qv) / det;
          if (v < 0.0 || u + v > 1.0) return false;
          if (e2.dot(qv) / det <= 0.0) return false;
          w += det > 0.0 ? -1 : 1;  // det > 0: the ray meets the front (outer) side: entering
          return false;
        });
    return w;
  };
  const auto dir = [](int i) {
    return Eigen::Vector3d(kDirs[static_cast<std::size_t>(i)][0], kDirs[static_cast<std::size_t>(i)][1],
                           kDirs[static_cast<std::size_t>(i)][2])
        .normalized();
  };
  const bool i0 = winding(dir(0)) != 0;
  const bool i1 = winding(dir(1)) != 0;
  if (i0 == i1) return i0;
  return winding(dir(2)) != 0;
}

Eigen::Vector3d StencilImpl::core_middle(const Eigen::Vector3d& tip) const noexcept {
  return Eigen::Vector3d(tip.x(), tip.y(), tip.z() + 0.5 * (touch_tool_.z0_mm + touch_tool_.z1_mm));
}

bool StencilImpl::collides(const MachinePoint& p_M) const noexcept {
  if (!p_M.all_finite()) return true;
  if (p_M.z() < plane_z_mm_ - kTouchMm) return true;
  if (bvh_.empty()) return false;
  if (surface_hit(p_M.v, touch_tool_)) return true;
  // Touching no surface: the tool is wholly outside or wholly inside a solid.
  // Ask at the middle of the core, which is then off every surface (the tip
  // itself may lie exactly on a face the tool merely touches).
  return inside_solid(core_middle(p_M.v));
}

const ToolModel* StencilImpl::start_tool_at(const Eigen::Vector3d& p) const noexcept {
  for (const ToolModel& t : start_tools_) {
    if (!surface_hit(p, t)) return &t;
  }
  return nullptr;
}

bool StencilImpl::sweep_collides(const MachinePoint& a_M, const MachinePoint& b_M) const noexcept {
  if (!a_M.all_finite() || !b_M.all_finite()) return true;
  if (std::min(a_M.z(), b_M.z()) < plane_z_mm_ - kTouchMm) return true;
  if (bvh_.empty()) return false;
  // A move that even the loosest start tool, shrunk once more, clearly
  // meets on a recent hit is refused whichever way the checks below go:
  // each of them would find a hit.
  if (recent_clear_hit(a_M.v, b_M.v, start_tools_.back())) return true;
  // The sweeps cull along the last search's contact normals (LastNormals):
  // any direction is an exact cull, and these see the curve of the surface
  // the tool slides on.
  const CullAxes axes = last_normals(id_);
  // A start inside the touch margin (where a braking step can land: it lies
  // inside a sweep an earlier step verified, and GJK on that sweep's hull is
  // only good to about 1e-10 mm) is judged with the start tool nearest_free()
  // searches from there, or every move would be refused and the tool would
  // stand still for good. The search's stops bring the tool back outside
  // the margin.
  const Triangle* hit = nullptr;
  if (swept_hit(a_M.v, b_M.v, touch_tool_, axes, &hit)) {
    // Most moves the braking guard refuses run well into the part: the
    // loosest start tool meets the same triangle, so whichever tool the
    // start takes, the move is refused, without a walk for the start.
    const ToolCore deep_a = core_at(start_tools_.back(), a_M.v), deep_b = core_at(start_tools_.back(), b_M.v);
    if (hit == nullptr || tool_closer_than(deep_b, hull_of(*hit), kContactEpsMm, tune_.exact_cylinders) ||
        tool_closer_than(deep_a, swept_hull_of(*hit, b_M.v - a_M.v), kContactEpsMm, tune_.exact_cylinders))
      return true;
    if (!surface_hit(a_M.v, touch_tool_)) return true;
    const ToolModel* loose = start_tool_at(a_M.v);
    if (loose == nullptr || swept_hit(a_M.v, b_M.v, *loose, axes)) return true;
  }
  // A connected swept volume that meets no surface lies wholly inside or
  // wholly outside: the start decides.
  return inside_solid(core_middle(a_M.v));
}

double StencilImpl::clearance_mm(const MachinePoint& p_M, double max_mm) const noexcept {
  const ToolCore core = core_at(tool_, p_M.v);
  double best = max_mm;
  bvh_.visit([&](const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) { return box_far(core, lo, hi, best); },
             [&](const Triangle& t) {
               if (box_far(core, lo_of(t), hi_of(t), best)) return false;
               best = std::min(best, std::max(0.0, tool_distance(core, hull_of(t))));
               return best <= 0.0;
             });
  return best;
}

}  // namespace telemill::mesh
