// The swept queries: whether the tool moving a -> b meets a triangle, by a
// walk of the index, among the triangles one walk gathered, or on the
// triangles this thread's recent queries met.
#include "stencil_impl.hpp"

namespace telemill::mesh {

bool StencilImpl::recent_clear_hit(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                   const ToolModel& tool) const noexcept {
  const RecentHits& recent = recent_hits(id_);
  if (!tune_.recent_hits || recent.count == 0) return false;
  const ToolModel deep = tool.eroded(kClearHitMm);
  const ToolCore deep_a = core_at(deep, a), deep_b = core_at(deep, b);
  const Eigen::Vector3d d = b - a;
  const MovingCore moving(deep_a, d);
  // Most recent triangles a query tries past their box are not met (the
  // tool slides along them a skin away, or has left them), and GJK is
  // dearest on those, the tool being that near. Their own planes pass over
  // many before GJK. Passing one over changes no answer: the walk decides.
  const PlaneCulls planes(tune_.plane_culls, CullAxes{}, deep_a, d, kContactEpsMm);
  for (int i = 0; i < recent.count; ++i) {
    const Triangle& t = bvh_.triangles()[recent.triangle[static_cast<std::size_t>(i)]];
    if (swept_box_far(moving, lo_of(t), hi_of(t), kContactEpsMm)) continue;
    if (planes.triangle_far(t, bvh_.plane_of(t))) continue;
    if (closer_than(deep_b, hull_of(t), kContactEpsMm, t) || closer_than(deep_a, swept_hull_of(t, d), kContactEpsMm, t))
      return true;
  }
  return false;
}

// The tool (`tool`) moving a -> b against one triangle, and against a node,
// as a swept query about what comes within threshold_mm of it tests them.
// The end is tested on its own too: a move tangent to a face makes the
// swept hull flat, where GJK's answer is least accurate (to ~1e-7 mm); the
// static test is well conditioned, and the next step starts there. One walk
// serves both: whatever the swept tool keeps clear of, the tool at the end
// does too, so the swept culls hold for both tests.
class StencilImpl::SweptTest {
 public:
  SweptTest(const StencilImpl& s, const Eigen::Vector3d& a, const Eigen::Vector3d& b, const ToolModel& tool,
            const CullAxes& axes, double threshold_mm, bool second_opinion)
      : s_(s),
        core_(core_at(tool, a)),
        end_(core_at(tool, b)),
        d_(b - a),
        moving_(core_, d_),
        planes_(s.tune_.plane_culls, axes, core_, d_, threshold_mm),
        end_planes_(s.tune_.plane_culls, axes, end_, Eigen::Vector3d::Zero(), threshold_mm),
        threshold_(threshold_mm),
        second_opinion_(second_opinion) {}
  double need_mm() const { return 0.5 * moving_.d_norm + threshold_; }
  bool node_far(const BvhNode& nd, double& key) const {
    return swept_box_far(moving_, nd.lo, nd.hi, threshold_, &key) || planes_.node_far(nd);
  }
  bool meets(const Triangle& t) const {
    const Eigen::Vector3d lo = lo_of(t), hi = hi_of(t);
    if (swept_box_far(moving_, lo, hi, threshold_)) return false;
    const TrianglePlane& own = s_.bvh_.plane_of(t);
    // What the swept tool keeps clear of along a plane, the tool at the end
    // does too: one plane test serves both.
    if (planes_.triangle_far(t, own)) return false;
    return (!box_far(end_, lo, hi, threshold_) && !end_planes_.triangle_far(t, own) &&
            s_.closer_than(end_, hull_of(t), threshold_, t)) ||
           (s_.closer_than(core_, swept_hull_of(t, d_), threshold_, t) &&
            !(second_opinion_ && leaves_along_separation(core_, t, d_, threshold_)));
  }

 private:
  const StencilImpl& s_;
  ToolCore core_, end_;
  Eigen::Vector3d d_;
  MovingCore moving_;
  PlaneCulls planes_, end_planes_;
  double threshold_;
  bool second_opinion_;
};

bool StencilImpl::swept_hit(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const ToolModel& tool,
                            const CullAxes& axes, const Triangle** hit) const noexcept {
  // The recent hits are not tried where the caller asks which triangle was
  // met (the braking guard's check, which goes on to test that triangle):
  // the walk's first hit, and so the rest of that check, would then depend
  // on what came before.
  if (hit == nullptr && recent_clear_hit(a, b, tool)) return true;
  const SweptTest test(*this, a, b, tool, axes, kContactEpsMm, true);
  const Triangle* met = nullptr;
  const bool stopped = walk(
      0.5 * (a + b), test.need_mm(), [&](const BvhNode& nd, double& key) { return test.node_far(nd, key); },
      [&](const Triangle& t) {
        if (!test.meets(t)) return false;
        met = &t;
        return true;
      });
  if (met) {
    remember_hit(recent_hits(id_), static_cast<std::uint32_t>(met - bvh_.triangles().data()));
    if (hit) *hit = met;
  }
  return stopped;
}

bool StencilImpl::gather_near(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const ToolModel& tool,
                              const CullAxes& axes, double reach_mm, NearTriangles& out) const noexcept {
  // Without the second opinion, which only takes hits away.
  const SweptTest test(*this, a, b, tool, axes, reach_mm, false);
  out.count = 0;
  const bool overflow = walk(
      0.5 * (a + b), test.need_mm(), [&](const BvhNode& nd, double& key) { return test.node_far(nd, key); },
      [&](const Triangle& t) {
        if (!test.meets(t)) return false;
        if (out.count == NearTriangles::kCapacity) return true;
        out.t[static_cast<std::size_t>(out.count++)] = &t;
        return false;
      });
  return !overflow;
}

bool StencilImpl::swept_hit_among(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const ToolModel& tool,
                                  const CullAxes& axes, const NearTriangles& near) const noexcept {
  const SweptTest test(*this, a, b, tool, axes, kContactEpsMm, true);
  for (int i = 0; i < near.count; ++i) {
    const Triangle& t = *near.t[static_cast<std::size_t>(i)];
    if (test.meets(t)) {
      remember_hit(recent_hits(id_), static_cast<std::uint32_t>(&t - bvh_.triangles().data()));
      return true;
    }
  }
  return false;
}

}  // namespace telemill::mesh
