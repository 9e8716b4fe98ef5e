#pragma once
// A bounding-volume hierarchy of axis-aligned boxes over triangles, built
// once at set-up and queried in the analysis loop without allocation. Our own
// index rather than FCL's: the tool is always a vertical cylinder (grown by a
// ball), whose exact distance to a box is two lines, so pruning is exact and
// cheap, and the traversal stops as soon as a boolean question is answered.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "telemill/mesh/triangle_mesh.hpp"

namespace telemill::mesh {

struct Triangle {
  Eigen::Vector3d a, b, c;
};

// A triangle's own plane as a slab of no thickness (up to rounding):
// dmin <= n . p <= dmax over its vertices, n its unit normal. Kept beside
// the triangles because every query tests it for every triangle that passes
// its box, and computing it there each time costs a cross product, a square
// root and a division. A degenerate
// triangle has n = 0 and dmin = dmax = 0, which no plane cull rejects.
struct TrianglePlane {
  Eigen::Vector3d n{Eigen::Vector3d::Zero()};
  double dmin{0.0}, dmax{0.0};
  explicit TrianglePlane(const Triangle& t);
  TrianglePlane() = default;
};

struct BvhNode {
  Eigen::Vector3d lo, hi;
  // A slab that holds every triangle of the node, dmin <= n . p <= dmax, with
  // n the unit mean of their normals. Where the triangles are nearly
  // coplanar it is thin, and it bounds a patch of a sloping or concave
  // surface far tighter than the box, whose corners stand off the patch by
  // up to the box's height.
  Eigen::Vector3d n{Eigen::Vector3d::UnitZ()};
  double dmin{0.0}, dmax{0.0};
  std::uint32_t first_or_right{0};  // leaf: first triangle; inner: right child (left child is this + 1)
  std::uint32_t count{0};           // triangles in a leaf, 0 for an inner node
};

class TriangleBvh {
 public:
  static constexpr int kMaxDepth = 96;

  TriangleBvh() = default;
  explicit TriangleBvh(std::vector<Triangle> triangles);

  const std::vector<Triangle>& triangles() const { return tris_; }
  const std::vector<BvhNode>& nodes() const { return nodes_; }
  // The plane of a triangle of triangles().
  const TrianglePlane& plane_of(const Triangle& t) const noexcept {
    return planes_[static_cast<std::size_t>(&t - tris_.data())];
  }
  bool empty() const { return tris_.empty(); }
  std::size_t memory_bytes() const {
    return tris_.capacity() * sizeof(Triangle) + planes_.capacity() * sizeof(TrianglePlane) +
           nodes_.capacity() * sizeof(BvhNode);
  }

  // Visits every leaf whose box `prune(lo, hi)` does not reject, calling
  // leaf(triangle) for its triangles; leaf returning true stops the walk.
  // Returns true when stopped early.
  template <typename Prune, typename Leaf>
  bool visit(Prune&& prune, Leaf&& leaf) const noexcept {
    if (nodes_.empty()) return false;
    std::array<std::uint32_t, kMaxDepth> stack{};
    int top = 0;
    stack[static_cast<std::size_t>(top++)] = 0;
    while (top > 0) {
      const BvhNode& nd = nodes_[stack[static_cast<std::size_t>(--top)]];
      if (prune(nd.lo, nd.hi)) continue;
      if (nd.count > 0) {
        if (visit_leaf(nd, leaf)) return true;
      } else {
        const auto self = static_cast<std::uint32_t>(&nd - nodes_.data());
        stack[static_cast<std::size_t>(top++)] = nd.first_or_right;
        stack[static_cast<std::size_t>(top++)] = self + 1;
      }
    }
    return false;
  }

  // The same walk, nearest first: cull(node, key) rejects a node or sets a
  // key, and of two children the one with the smaller key is walked first.
  // A search that narrows as it finds (the first contact along a move) then
  // meets its answer early and prunes the rest.
  template <typename Cull, typename Leaf>
  bool visit_ordered(Cull&& cull, Leaf&& leaf) const noexcept {
    return walk_ordered(cull, [&](const BvhNode& nd) { return visit_leaf(nd, leaf); });
  }

  // The leaves the same walk reaches, nearest first, into out[0, capacity):
  // how many, or -1 when there are more.
  template <typename Cull>
  int collect_leaves(Cull&& cull, std::uint32_t* out, int capacity) const noexcept {
    int n = 0;
    const bool overflow = walk_ordered(cull, [&](const BvhNode& nd) {
      if (n == capacity) return true;
      out[n++] = static_cast<std::uint32_t>(&nd - nodes_.data());
      return false;
    });
    return overflow ? -1 : n;
  }

  // The walk of visit_ordered over leaves collected before: each leaf that
  // cull keeps, in the order given.
  template <typename Cull, typename Leaf>
  bool visit_leaves(const std::uint32_t* leaves, int count, Cull&& cull, Leaf&& leaf) const noexcept {
    for (int i = 0; i < count; ++i) {
      const BvhNode& nd = nodes_[leaves[i]];
      double key = 0.0;
      if (!cull(nd, key) && visit_leaf(nd, leaf)) return true;
    }
    return false;
  }

 private:
  template <typename Leaf>
  bool visit_leaf(const BvhNode& nd, Leaf& leaf) const noexcept {
    for (std::uint32_t i = 0; i < nd.count; ++i) {
      if (leaf(tris_[nd.first_or_right + i])) return true;
    }
    return false;
  }

  // Nearest-first walk calling on_leaf(node) for each leaf kept; on_leaf
  // returning true stops it, and so does the walk.
  template <typename Cull, typename OnLeaf>
  bool walk_ordered(Cull& cull, OnLeaf&& on_leaf) const noexcept {
    if (nodes_.empty()) return false;
    double key = 0.0;
    if (cull(nodes_[0], key)) return false;
    std::array<std::uint32_t, kMaxDepth> stack{};
    int top = 0;
    stack[static_cast<std::size_t>(top++)] = 0;
    while (top > 0) {
      const std::uint32_t index = stack[static_cast<std::size_t>(--top)];
      const BvhNode& nd = nodes_[index];
      if (nd.count > 0) {
        if (on_leaf(nd)) return true;
        continue;
      }
      // Children are culled when their parent is opened, so with what the
      // search knows by then.
      const std::uint32_t left = index + 1, right = nd.first_or_right;
      double kl = 0.0, kr = 0.0;
      const bool keep_l = !cull(nodes_[left], kl);
      const bool keep_r = !cull(nodes_[right], kr);
      if (keep_l && keep_r) {
        const bool left_first = kl <= kr;
        stack[static_cast<std::size_t>(top++)] = left_first ? right : left;
        stack[static_cast<std::size_t>(top++)] = left_first ? left : right;
      } else if (keep_l) {
        stack[static_cast<std::size_t>(top++)] = left;
      } else if (keep_r) {
        stack[static_cast<std::size_t>(top++)] = right;
      }
    }
    return false;
  }

  std::uint32_t build(std::uint32_t first, std::uint32_t count, std::vector<Eigen::Vector3d>& centroids, int depth);
  void set_slab(BvhNode& node, std::uint32_t first, std::uint32_t count) const;

  std::vector<Triangle> tris_;
  std::vector<TrianglePlane> planes_;  // in the order of tris_
  std::vector<BvhNode> nodes_;
};

// Triangles of a mesh, in a form the BVH takes.
std::vector<Triangle> triangles_of(const TriangleMesh& mesh);

}  // namespace telemill::mesh
