#include "telemill/mesh/triangle_bvh.hpp"

#include <algorithm>
#include <limits>
#include <numeric>

namespace telemill::mesh {
namespace {
constexpr std::uint32_t kLeafSize = 4;
}

std::vector<Triangle> triangles_of(const TriangleMesh& m) {
  std::vector<Triangle> out;
  out.reserve(m.triangles.size());
  for (const auto& t : m.triangles) out.push_back({m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]]});
  return out;
}

TrianglePlane::TrianglePlane(const Triangle& t) {
  const Eigen::Vector3d cross = (t.b - t.a).cross(t.c - t.a);
  const double len = cross.norm();
  if (!(len > 0.0)) return;
  n = cross / len;
  const double da = n.dot(t.a), db = n.dot(t.b), dc = n.dot(t.c);
  dmin = std::min({da, db, dc});
  dmax = std::max({da, db, dc});
}

TriangleBvh::TriangleBvh(std::vector<Triangle> triangles) : tris_(std::move(triangles)) {
  if (tris_.empty()) return;
  std::vector<Eigen::Vector3d> centroids(tris_.size());
  for (std::size_t i = 0; i < tris_.size(); ++i) centroids[i] = (tris_[i].a + tris_[i].b + tris_[i].c) / 3.0;
  nodes_.reserve(2 * tris_.size() / kLeafSize + 2);
  build(0, static_cast<std::uint32_t>(tris_.size()), centroids, 0);
  planes_.reserve(tris_.size());
  for (const Triangle& t : tris_) planes_.emplace_back(t);
}

// The node's slab: the area-weighted mean normal of its triangles (outward,
// as the loader guarantees) and the extent of their vertices along it. Any
// unit direction gives a valid slab; where the normals cancel (both sides of
// a thin wall) it is thick and simply culls nothing.
void TriangleBvh::set_slab(BvhNode& node, std::uint32_t first, std::uint32_t count) const {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::uint32_t i = first; i < first + count; ++i) {
    const Triangle& t = tris_[i];
    sum += (t.b - t.a).cross(t.c - t.a);
  }
  node.n = sum.norm() > 0.0 ? Eigen::Vector3d(sum.normalized()) : Eigen::Vector3d::UnitZ();
  node.dmin = std::numeric_limits<double>::infinity();
  node.dmax = -node.dmin;
  for (std::uint32_t i = first; i < first + count; ++i) {
    const Triangle& t = tris_[i];
    for (const Eigen::Vector3d* v : {&t.a, &t.b, &t.c}) {
      const double d = node.n.dot(*v);
      node.dmin = std::min(node.dmin, d);
      node.dmax = std::max(node.dmax, d);
    }
  }
}

// Median split on the longest axis of the centroids' box: balanced, so the
// depth stays near log2(n / 4) and the fixed traversal stack cannot overflow.
std::uint32_t TriangleBvh::build(std::uint32_t first, std::uint32_t count, std::vector<Eigen::Vector3d>& centroids,
                                 int depth) {
  const auto index = static_cast<std::uint32_t>(nodes_.size());
  nodes_.emplace_back();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  Eigen::Vector3d clo = lo, chi = hi;
  for (std::uint32_t i = first; i < first + count; ++i) {
    const Triangle& t = tris_[i];
    lo = lo.cwiseMin(t.a).cwiseMin(t.b).cwiseMin(t.c);
    hi = hi.cwiseMax(t.a).cwiseMax(t.b).cwiseMax(t.c);
    clo = clo.cwiseMin(centroids[i]);
    chi = chi.cwiseMax(centroids[i]);
  }
  nodes_[index].lo = lo;
  nodes_[index].hi = hi;
  set_slab(nodes_[index], first, count);
  if (count <= kLeafSize || depth >= kMaxDepth / 2 - 2) {
    nodes_[index].first_or_right = first;
    nodes_[index].count = count;
    return index;
  }
  int axis = 0;
  (chi - clo).maxCoeff(&axis);
  const std::uint32_t half = count / 2;
  // Sort triangles and centroids together through a permutation.
  std::vector<std::uint32_t> perm(count);
  std::iota(perm.begin(), perm.end(), first);
  std::nth_element(perm.begin(), perm.begin() + half, perm.end(),
                   [&](std::uint32_t x, std::uint32_t y) { return centroids[x][axis] < centroids[y][axis]; });
  std::vector<Triangle> t2(count);
  std::vector<Eigen::Vector3d> c2(count);
  for (std::uint32_t i = 0; i < count; ++i) {
    t2[i] = tris_[perm[i]];
    c2[i] = centroids[perm[i]];
  }
  std::copy(t2.begin(), t2.end(), tris_.begin() + first);
  std::copy(c2.begin(), c2.end(), centroids.begin() + first);
  build(first, half, centroids, depth + 1);
  const std::uint32_t right = build(first + half, count - half, centroids, depth + 1);
  nodes_[index].first_or_right = right;
  nodes_[index].count = 0;
  return index;
}

}  // namespace telemill::mesh
