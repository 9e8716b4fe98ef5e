#include "telemill/machine_site/fcl_part_guard.hpp"

#include <fcl/fcl.h>
#include <fcl/narrowphase/detail/convexity_based_algorithm/gjk.h>
#include <fcl/narrowphase/detail/convexity_based_algorithm/minkowski_diff.h>
#include <fcl/narrowphase/detail/traversal/collision/mesh_shape_collision_traversal_node.h>
#include <fcl/narrowphase/detail/traversal/collision_node.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "telemill/mesh/mesh_stencil.hpp"

namespace telemill::machine_site {

namespace {

using Model = fcl::BVHModel<fcl::OBBRSSd>;

// FCL's own GJK settings for its independent solver.
constexpr unsigned kGjkIterations = 128;
constexpr double kGjkTolerance = 1e-6;

// Below this length a move is checked as the tool at its end: the two ends'
// vertices would lie within the distance (sqrt of FCL's GJK tolerance, 1e-3
// mm) at which GJK takes two support points for one and stops. What that
// leaves out is at most the move's length, counted in the resolution.
constexpr double kShortMove_mm = 2e-3;

// One ring of the tool's inscribed polytope: radius and height above the tip.
struct Ring {
  double radius_mm;
  double z_mm;
};

// A triangle is dropped before GJK when the shape lies wholly on one side of
// its plane by more than this (mm, times the length of the plane's normal).
constexpr double kCullMargin_mm = 1e-9;

// The shape of the current query in machine coordinates, with its support
// function in closed form: a capsule (a segment and a radius) or the hull of
// the rings at two tips. The vertex scan FCL does for a convex shape is a
// loop over every vertex; here a ring's farthest corner is the one nearest
// in angle to the direction.
struct ShapeSupport {
  bool capsule{false};
  Eigen::Vector3d p{Eigen::Vector3d::Zero()}, q{Eigen::Vector3d::Zero()};  // segment, or the two tips
  double radius_mm{0.0};
  Eigen::Vector3d centre{Eigen::Vector3d::Zero()};  // a point inside, for GJK's first direction
  const std::vector<Ring>* rings{nullptr};
  const std::vector<double>* cos_{nullptr};
  const std::vector<double>* sin_{nullptr};

  // max over the shape of w . x
  double support(const Eigen::Vector3d& w) const noexcept {
    const double ends = std::max(w.dot(p), w.dot(q));
    if (capsule) return ends + radius_mm * w.norm();
    double corner = 0.0;  // max over a unit ring's corners of w_xy . corner
    if (w.x() != 0.0 || w.y() != 0.0) {
      const auto n = static_cast<long>(cos_->size());
      long k = std::lround(std::atan2(w.y(), w.x()) * static_cast<double>(n) / (2.0 * std::numbers::pi));
      k = ((k % n) + n) % n;
      const auto i = static_cast<std::size_t>(k);
      corner = w.x() * (*cos_)[i] + w.y() * (*sin_)[i];
    }
    double best = -std::numeric_limits<double>::infinity();
    for (const Ring& r : *rings) best = std::max(best, r.radius_mm * corner + r.z_mm * w.z());
    return ends + best;
  }
};

// FCL's GJK on a shape against one triangle, without the penetration step
// FCL runs after it (it allocates, and when it fails FCL reports no
// collision). A run that does not converge is taken for a hit.
struct BooleanGjk {
  mutable std::uint64_t failures{0};
  mutable std::uint64_t runs{0};    // GJK runs (triangles the culls let through)
  mutable std::uint64_t leaves{0};  // triangles the box tests let through
  // The shape being tested, for the plane cull (triangles in machine
  // coordinates: the part's transform is the identity).
  const ShapeSupport* shape{nullptr};

  template <typename Shape>
  bool run(const Shape& s, const fcl::Transform3d& tf_shape, const fcl::Vector3d& p1, const fcl::Vector3d& p2,
           const fcl::Vector3d& p3, const fcl::Transform3d& tf_tri) const {
    ++leaves;
    if (shape != nullptr) {
      // Most triangles the box test lets through lie beside or under the
      // tool, their plane clear of it: settle those without GJK.
      const Eigen::Vector3d n = (p2 - p1).cross(p3 - p1);
      const double d = n.dot(p1);
      const double eps = kCullMargin_mm * n.norm();
      if (shape->support(n) < d - eps || -shape->support(-n) > d + eps) return false;
    }
    ++runs;
    fcl::TriangleP<double> tri(p1, p2, p3);
    fcl::detail::MinkowskiDiff<double> md;
    md.shapes[0] = &s;
    md.shapes[1] = &tri;
    md.toshape1.noalias() = tf_tri.linear().transpose() * tf_shape.linear();
    md.toshape0 = tf_shape.inverse(Eigen::Isometry) * tf_tri;
    fcl::detail::GJK<double> gjk(kGjkIterations, kGjkTolerance);
    // GJK's first direction: from the triangle to the shape (in the shape's
    // frame), which starts it on the features that face each other; FCL's
    // own default is (-1, 0, 0).
    fcl::Vector3d ray(-1.0, 0.0, 0.0);
    if (shape != nullptr) {
      const Eigen::Vector3d r = tf_shape.linear().transpose() * (shape->centre - (p1 + p2 + p3) / 3.0);
      if (r.squaredNorm() > 0.0) ray = r;
    }
    const auto status = gjk.evaluate(md, ray);
    if (status == fcl::detail::GJK<double>::Failed) {
      ++failures;
      return true;
    }
    return status == fcl::detail::GJK<double>::Inside;
  }

  // No contact point, depth or normal: a query that asks for them (the
  // guard's never do) gets zeros.
  static void no_contact(fcl::Vector3d* point, double* depth, fcl::Vector3d* normal) {
    if (point != nullptr) point->setZero();
    if (depth != nullptr) *depth = 0.0;
    if (normal != nullptr) normal->setZero();
  }

  // The two forms the mesh-shape traversal nodes call.
  template <typename Shape>
  bool shapeTriangleIntersect(const Shape& s, const fcl::Transform3d& tf1, const fcl::Vector3d& p1,
                              const fcl::Vector3d& p2, const fcl::Vector3d& p3, const fcl::Transform3d& tf2,
                              fcl::Vector3d* point, double* depth, fcl::Vector3d* normal) const {
    no_contact(point, depth, normal);
    return run(s, tf1, p1, p2, p3, tf2);
  }
  template <typename Shape>
  bool shapeTriangleIntersect(const Shape& s, const fcl::Transform3d& tf, const fcl::Vector3d& p1,
                              const fcl::Vector3d& p2, const fcl::Vector3d& p3, fcl::Vector3d* point, double* depth,
                              fcl::Vector3d* normal) const {
    no_contact(point, depth, normal);
    return run(s, tf, p1, p2, p3, fcl::Transform3d::Identity());
  }
};

// Sign of the orientation of p against the edge u -> v in the XY plane, ties
// broken as if p were moved by (eps, eps^2): every point then lies strictly
// on one side of every edge, so a point on a shared edge or vertex is counted
// in exactly one of the triangles around it. The edge is evaluated from its
// lower vertex index, so both triangles that share it get the same rounding.
int edge_side(const fcl::Vector3d* vs, std::size_t iu, std::size_t iv, const Eigen::Vector3d& p) noexcept {
  const bool swapped = iv < iu;
  const fcl::Vector3d& u = vs[swapped ? iv : iu];
  const fcl::Vector3d& v = vs[swapped ? iu : iv];
  const double o = (v.x() - u.x()) * (p.y() - u.y()) - (v.y() - u.y()) * (p.x() - u.x());
  int s = 0;
  if (o != 0.0) {
    s = o > 0.0 ? 1 : -1;
  } else if (v.y() != u.y()) {
    s = u.y() > v.y() ? 1 : -1;
  } else if (v.x() != u.x()) {
    s = v.x() > u.x() ? 1 : -1;
  }
  return swapped ? -s : s;
}

// FCL's mesh-shape traversal node, with one more test of each node of the
// part's tree: the node's box against the tool's shape itself along the
// box's three axes (FCL tests it against the shape's box only). Under a
// ball end mill resting on a surface, the shape's box holds thousands of
// triangles the ball is clear of; this prunes them by the subtree.
template <typename Shape>
class CullingNode final : public fcl::detail::MeshShapeCollisionTraversalNodeOBBRSS<Shape, BooleanGjk> {
 public:
  const ShapeSupport* shape{nullptr};

  // True when the node and the shape are disjoint (FCL's convention).
  bool BVTesting(int b1, int b2) const override {
    if (fcl::detail::MeshShapeCollisionTraversalNodeOBBRSS<Shape, BooleanGjk>::BVTesting(b1, b2)) return true;
    if (shape == nullptr) return false;
    const fcl::OBBd& box = this->model1->getBV(b1).bv.obb;
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d u = box.axis.col(i);
      const double c = u.dot(box.To), e = box.extent[i];
      if (shape->support(u) < c - e - kCullMargin_mm || -shape->support(-u) > c + e + kCullMargin_mm) return true;
    }
    return false;
  }
};

}  // namespace

struct FclPartGuard::Impl {
  std::shared_ptr<Model> model;
  std::size_t triangles{0};
  mesh::ToolModel tool;  // shrunk by the tolerance
  double plane_z_mm{0.0};
  std::string description;
  FclGuardOptions opt;
  double shape_error_mm{0.0};
  bool ball{false};
  std::vector<Ring> rings;         // flat and bull-nose: the whole tool; ball: the shank
  std::vector<double> cos_, sin_;  // prism corners

  std::shared_ptr<std::vector<fcl::Vector3d>> hull_vertices;
  std::shared_ptr<fcl::Convexd> hull;
  fcl::Capsuled cap_low{1.0, 0.0};
  fcl::Capsuled cap_high{1.0, 0.0};
  BooleanGjk gjk;
  ShapeSupport support;
  fcl::CollisionRequestd request{1, false};
  fcl::CollisionResultd result;

  // The hull of the rings at tips a and b into hull_vertices, and its box.
  fcl::OBBd fill_hull(const Eigen::Vector3d& a, const Eigen::Vector3d& b) noexcept {
    std::vector<fcl::Vector3d>& v = *hull_vertices;
    const std::size_t n = cos_.size();
    constexpr double kInf = std::numeric_limits<double>::infinity();
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(kInf), hi = Eigen::Vector3d::Constant(-kInf);
    std::size_t k = 0;
    for (const Eigen::Vector3d* tip : {&a, &b}) {
      for (const Ring& r : rings) {
        for (std::size_t i = 0; i < n; ++i) {
          const fcl::Vector3d q(tip->x() + r.radius_mm * cos_[i], tip->y() + r.radius_mm * sin_[i], tip->z() + r.z_mm);
          v[k++] = q;
          lo = lo.cwiseMin(q);
          hi = hi.cwiseMax(q);
        }
      }
    }
    fcl::OBBd box;
    box.axis.setIdentity();
    box.To = 0.5 * (lo + hi);
    box.extent = 0.5 * (hi - lo);
    return box;
  }

  // A capsule of radius cap.radius from centre p to centre q, its transform and box.
  static fcl::OBBd place_capsule(fcl::Capsuled& cap, const Eigen::Vector3d& p, const Eigen::Vector3d& q,
                                 fcl::Transform3d& tf) noexcept {
    const Eigen::Vector3d d = q - p;
    const double len = d.norm();
    cap.lz = len;
    tf.setIdentity();
    if (len > 0.0)
      tf.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), d / len).toRotationMatrix();
    tf.translation() = 0.5 * (p + q);
    fcl::OBBd box;
    box.axis = tf.linear();
    box.To = tf.translation();
    box.extent = Eigen::Vector3d(cap.radius, cap.radius, 0.5 * len + cap.radius);
    return box;
  }

  template <typename Shape>
  bool meets(const Shape& shape, const fcl::Transform3d& tf, const fcl::OBBd& box) noexcept {
    CullingNode<Shape> node;
    node.shape = gjk.shape;
    node.model1 = model.get();
    node.tf1.setIdentity();
    node.model2 = &shape;
    node.tf2 = tf;
    node.nsolver = &gjk;
    node.model2_bv.obb = box;  // the OBBRSS overlap test reads only the OBB
    node.vertices = model->vertices;
    node.tri_indices = model->tri_indices;
    node.request = request;
    node.result = &result;
    node.cost_density = 1.0;
    result.clear();
    fcl::detail::collide<double>(&node, nullptr);
    return result.isCollision();
  }

  void support_capsule(const Eigen::Vector3d& p, const Eigen::Vector3d& q, double r) noexcept {
    support.capsule = true;
    support.p = p;
    support.q = q;
    support.radius_mm = r;
    support.centre = 0.5 * (p + q);
  }
  void support_hull(const Eigen::Vector3d& a, const Eigen::Vector3d& b) noexcept {
    support.capsule = false;
    support.p = a;
    support.q = b;
    support.centre = 0.5 * (a + b) + Eigen::Vector3d(0.0, 0.0, 0.5 * (rings.front().z_mm + rings.back().z_mm));
    support.rings = &rings;
    support.cos_ = &cos_;
    support.sin_ = &sin_;
  }

  bool swept_meets(const Eigen::Vector3d& a_in, const Eigen::Vector3d& b) noexcept {
    const Eigen::Vector3d a = (b - a_in).norm() < kShortMove_mm ? b : a_in;
    fcl::Transform3d tf;
    if (ball) {
      const Eigen::Vector3d lift0(0.0, 0.0, tool.z0_mm), lift1(0.0, 0.0, tool.z1_mm);
      support_capsule(a + lift0, b + lift0, cap_low.radius);
      if (meets(cap_low, tf, place_capsule(cap_low, a + lift0, b + lift0, tf))) return true;
      support_hull(a, b);
      const fcl::OBBd box = fill_hull(a, b);
      if (meets(*hull, fcl::Transform3d::Identity(), box)) return true;
      support_capsule(a + lift1, b + lift1, cap_high.radius);
      return meets(cap_high, tf, place_capsule(cap_high, a + lift1, b + lift1, tf));
    }
    support_hull(a, b);
    const fcl::OBBd box = fill_hull(a, b);
    return meets(*hull, fcl::Transform3d::Identity(), box);
  }

  // Winding count of the solids around p along the ray up from it.
  bool inside_solid(const Eigen::Vector3d& p) const noexcept {
    const fcl::Vector3d* vs = model->vertices;
    const fcl::Triangle* ts = model->tri_indices;
    int winding = 0;
    for (std::size_t t = 0; t < triangles; ++t) {
      const std::size_t i0 = ts[t][0], i1 = ts[t][1], i2 = ts[t][2];
      const fcl::Vector3d &A = vs[i0], &B = vs[i1], &C = vs[i2];
      if (std::max({A.z(), B.z(), C.z()}) <= p.z()) continue;
      if (std::min({A.x(), B.x(), C.x()}) > p.x() || std::max({A.x(), B.x(), C.x()}) < p.x()) continue;
      if (std::min({A.y(), B.y(), C.y()}) > p.y() || std::max({A.y(), B.y(), C.y()}) < p.y()) continue;
      const int s0 = edge_side(vs, i0, i1, p), s1 = edge_side(vs, i1, i2, p), s2 = edge_side(vs, i2, i0, p);
      if (s0 == 0 || s0 != s1 || s1 != s2) continue;
      const fcl::Vector3d n = (B - A).cross(C - A);
      if (n.z() == 0.0) continue;
      const double z = A.z() - (n.x() * (p.x() - A.x()) + n.y() * (p.y() - A.y())) / n.z();
      if (z > p.z()) winding += s0;
    }
    return winding != 0;
  }
};

FclPartGuard::FclPartGuard(const std::vector<mesh::TriangleMesh>& bodies, const ToolShape& tool_shape,
                           double plane_z_mm, std::string description, FclGuardOptions options)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  if (!std::isfinite(options.tolerance_mm) || options.tolerance_mm < 0.0 || options.tolerance_mm >= 1.0) {
    throw std::invalid_argument("part guard: tolerance_mm must be in [0, 1) mm, got " +
                                std::to_string(options.tolerance_mm));
  }
  if (options.prism_sides < 6 || options.prism_sides > 256) {
    throw std::invalid_argument("part guard: prism_sides must be in [6, 256], got " +
                                std::to_string(options.prism_sides));
  }
  if (options.corner_rings < 1 || options.corner_rings > 32) {
    throw std::invalid_argument("part guard: corner_rings must be in [1, 32], got " +
                                std::to_string(options.corner_rings));
  }
  if (!std::isfinite(plane_z_mm)) throw std::invalid_argument("part guard: plane_z_mm must be finite");
  const mesh::ToolModel full = mesh::ToolModel::from(tool_shape);
  if (options.tolerance_mm >= full.a_mm + full.margin_mm) {
    throw std::invalid_argument("part guard: tolerance_mm must be below the tool radius");
  }
  m.opt = options;
  m.tool = full.eroded(options.tolerance_mm);
  m.plane_z_mm = plane_z_mm;
  m.description = std::move(description);

  m.model = std::make_shared<Model>();
  m.model->beginModel();
  for (const mesh::TriangleMesh& b : bodies) {
    std::vector<fcl::Vector3d> v(b.vertices.begin(), b.vertices.end());
    std::vector<fcl::Triangle> t;
    t.reserve(b.triangles.size());
    for (const auto& tri : b.triangles) t.emplace_back(tri[0], tri[1], tri[2]);
    if (!t.empty()) m.model->addSubModel(v, t);
    m.triangles += t.size();
  }
  m.model->endModel();
  if (m.triangles == 0) throw std::invalid_argument("part guard: the scene has no triangles");

  const int n = options.prism_sides;
  for (int i = 0; i < n; ++i) {
    const double th = 2.0 * std::numbers::pi * i / n;
    m.cos_.push_back(std::cos(th));
    m.sin_.push_back(std::sin(th));
  }
  const mesh::ToolModel& t = m.tool;
  const double side_r = t.a_mm + t.margin_mm;
  double sagitta = 0.0;
  m.ball = t.a_mm == 0.0 && t.margin_mm > 0.0;
  if (m.ball) {
    // The two capsules are exact; the prisms are the shank between them.
    m.rings = {{side_r, t.z0_mm}, {side_r, t.z1_mm}};
    m.cap_low.radius = t.margin_mm;
    m.cap_high.radius = t.margin_mm;
  } else if (t.margin_mm == 0.0) {
    m.rings = {{t.a_mm, t.z0_mm}, {t.a_mm, t.z1_mm}};
  } else {
    // Rings on the corner arcs at the bottom and the top of the tool.
    const int k = options.corner_rings;
    for (int i = 0; i <= k; ++i) {
      const double phi = 0.5 * std::numbers::pi * (k - i) / k;  // from the bottom up to the side
      m.rings.push_back({t.a_mm + t.margin_mm * std::cos(phi), t.z0_mm - t.margin_mm * std::sin(phi)});
    }
    for (int i = 0; i <= k; ++i) {
      const double phi = 0.5 * std::numbers::pi * i / k;
      m.rings.push_back({t.a_mm + t.margin_mm * std::cos(phi), t.z1_mm + t.margin_mm * std::sin(phi)});
    }
    sagitta = t.margin_mm * (1.0 - std::cos(0.25 * std::numbers::pi / k));
  }
  m.shape_error_mm = side_r * (1.0 - std::cos(std::numbers::pi / n)) + sagitta;
  m.hull_vertices = std::make_shared<std::vector<fcl::Vector3d>>(2 * m.rings.size() * m.cos_.size());
  m.fill_hull(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX());
  // FCL's independent GJK reads only a convex shape's vertices (its support
  // is a scan over them); the vertices are rewritten in place for every
  // move, so no faces are given.
  m.hull = std::make_shared<fcl::Convexd>(std::shared_ptr<const std::vector<fcl::Vector3d>>(m.hull_vertices), 0,
                                          std::make_shared<const std::vector<int>>());
  m.gjk.shape = options.plane_cull ? &m.support : nullptr;
  // Room for the one contact a boolean query records, made once.
  m.result.addContact(fcl::Contactd());
  m.result.clear();
}

FclPartGuard::~FclPartGuard() = default;

GuardVerdict FclPartGuard::check_move(const MachinePoint& from_M, const MachinePoint& to_M) noexcept {
  if (!from_M.all_finite() || !to_M.all_finite()) return {GuardHit::non_finite, 0.0};
  Impl& m = *impl_;
  const double low_z = std::min(from_M.z(), to_M.z());
  if (low_z < m.plane_z_mm - m.opt.tolerance_mm) return {GuardHit::plane, m.plane_z_mm - low_z};
  if (m.swept_meets(from_M.v, to_M.v)) return {GuardHit::part};
  return GuardVerdict::free();
}

GuardVerdict FclPartGuard::check_point(const MachinePoint& p_M) noexcept {
  const GuardVerdict v = check_move(p_M, p_M);
  if (v.enters()) return v;
  // The shrunk tool meets no surface, so it is wholly inside or outside each
  // solid: a point of its core tells which.
  const Impl& m = *impl_;
  const Eigen::Vector3d core = p_M.v + Eigen::Vector3d(0.0, 0.0, 0.5 * (m.tool.z0_mm + m.tool.z1_mm));
  if (m.inside_solid(core)) return {GuardHit::inside_solid};
  return GuardVerdict::free();
}

std::string FclPartGuard::describe() const {
  const Impl& m = *impl_;
  std::ostringstream os;
  os << "FCL on " << m.triangles << " triangles of " << m.description << " (BVHModel<OBBRSS>), "
     << (m.ball ? "capsules and " : "") << m.opt.prism_sides << "-sided prisms for the tool, shrunk by "
     << m.opt.tolerance_mm << " mm; refuses what enters deeper than " << resolution_mm()
     << " mm; plane z=" << m.plane_z_mm << " mm";
  return os.str();
}

double FclPartGuard::tolerance_mm() const noexcept {
  return impl_->opt.tolerance_mm;
}

double FclPartGuard::resolution_mm() const noexcept {
  return impl_->opt.tolerance_mm + impl_->shape_error_mm + kShortMove_mm;
}

std::size_t FclPartGuard::triangle_count() const noexcept {
  return impl_->triangles;
}

std::uint64_t FclPartGuard::gjk_failures() const noexcept {
  return impl_->gjk.failures;
}

std::uint64_t FclPartGuard::gjk_runs() const noexcept {
  return impl_->gjk.runs;
}

std::uint64_t FclPartGuard::leaf_tests() const noexcept {
  return impl_->gjk.leaves;
}

}  // namespace telemill::machine_site
