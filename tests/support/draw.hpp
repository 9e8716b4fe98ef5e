#pragma once
// Random vectors drawn in a fixed order. The arguments of one call are
// evaluated in an unspecified order, and GCC and clang differ (GCC from the
// last, clang from the first), so Eigen::Vector3d(u(rng), u(rng), u(rng))
// gives the same seed different inputs under the two compilers, and a
// randomized test that passes in one build runs other cases in the other.
// These draw z, then y, then x: the order of the GCC builds, whose recorded
// runs (contact counts, stall-free trajectories) therefore stay as they were.
#include <Eigen/Core>

namespace telemill::testing {

template <typename Dist, typename Rng>
Eigen::Vector3d draw3(Dist& dist, Rng& rng) {
  const double z = dist(rng);
  const double y = dist(rng);
  const double x = dist(rng);
  return {x, y, z};
}

template <typename Dist, typename Rng>
Eigen::Vector2d draw2(Dist& dist, Rng& rng) {
  const double y = dist(rng);
  const double x = dist(rng);
  return {x, y};
}

}  // namespace telemill::testing
