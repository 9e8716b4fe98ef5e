#pragma once
// Exact configuration-space stencils of the analytic scenes (thesis
// Appendix B), for the tool tip of a vertical tool whose body extends upward
// from the cutter.
//
// Every forbidden region except the plane has the form
//     O = { p : dist(p, K) < rho }
// for a convex "core" K, so O is convex, its nearest boundary point is
// k + rho (p - k)/|p - k| (k the nearest point of K), and the distance along
// a straight move is a convex function of the move parameter. The cores:
//   - ball end mill (radius r) on a sphere (centre c, radius R): K is the
//     vertical half-line going down from c - r e_z, rho = R + r (a sphere of
//     radius R + r above the equator, a vertical cylinder below it: the shank
//     meets the sphere there);
//   - flat end mill (radius r) on the sphere: K is the solid vertical
//     cylinder of radius r below c, rho = R (the flat top over the peak, a
//     torus-like quarter circle above the equator, a vertical cylinder wall
//     below it);
//   - ball end mill on an axis-aligned box (the thin wall): K is the box
//     extended downward and lowered by r, rho = r;
//   - the thesis's approximate flat end mill (cutting face only): K is the
//     horizontal disk of radius r at the sphere centre's height, rho = R.
// The tooling-protection plane forbids z < plane_z for the tip.
//
// The tool body is treated as unbounded upward: the analytic scenes are lower
// than the tool length, so that costs nothing and keeps the cores convex.

#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "telemill/core/scenes.hpp"
#include "telemill/core/stencil.hpp"

namespace telemill {

// Projections land this far outside a surface so that rounding never puts
// a projected point back inside (touching is allowed, but rounding is not
// exact). Far below any motor resolution.
inline constexpr double kProjectionMargin_mm = 1e-9;

struct ConvexCore {
  enum class Kind : std::uint8_t { none, half_line_down, cylinder_down, box_down, disk };
  Kind kind{Kind::none};
  Eigen::Vector3d apex{Eigen::Vector3d::Zero()};     // half line / cylinder / disk: top centre
  double core_radius_mm{0.0};                        // cylinder and disk radius
  Eigen::Vector3d box_min{Eigen::Vector3d::Zero()};  // box: x, y bounds; z bound unused (unbounded below)
  Eigen::Vector3d box_max{Eigen::Vector3d::Zero()};  // box: top at box_max.z()
  double rho_mm{0.0};                                // inflation radius

  // Nearest point of K to p.
  Eigen::Vector3d closest(const Eigen::Vector3d& p) const noexcept;
  // Distance from p to K (0 inside K).
  double distance(const Eigen::Vector3d& p) const noexcept { return (p - closest(p)).norm(); }
  bool inside(const Eigen::Vector3d& p) const noexcept;  // dist < rho
  // Nearest point of the boundary of O to p (plus kProjectionMargin_mm outward).
  Eigen::Vector3d project_out(const Eigen::Vector3d& p) const noexcept;
  // Outward unit normal of O at (or near) p.
  Eigen::Vector3d normal(const Eigen::Vector3d& p) const noexcept;
  // True when the segment a-b enters O (dist < rho somewhere).
  bool segment_enters(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const noexcept;
  // Horizontal slice of O at height z: nearest point of its boundary circle /
  // rounded rectangle to xy (outside the slice, with margin). False when O
  // does not reach height z.
  bool slice_project_out(double z, const Eigen::Vector2d& xy, Eigen::Vector2d& out) const noexcept;
};

enum class FlatBumpModel : std::uint8_t {
  exact,          // the exact configuration-space obstacle of the whole tool
  thesis_approx,  // Appendix B.2: cutting face only, horizontal correction in the slice, vertical at the peak
};

class AnalyticStencil final : public Stencil {
 public:
  explicit AnalyticStencil(const AnalyticSceneInfo& info, FlatBumpModel flat_model = FlatBumpModel::exact);

  bool collides(const MachinePoint& p_M) const noexcept override;
  bool sweep_collides(const MachinePoint& a_M, const MachinePoint& b_M) const noexcept override;
  Status nearest_free(const MachinePoint& from_M, const MachinePoint& target_M,
                      MachinePoint& out_M) const noexcept override;
  std::string describe() const override;

  // The nearest free point to target ignoring reachability (the global
  // projection onto free space), exposed for tests and tools.
  Eigen::Vector3d project_free(const Eigen::Vector3d& target) const noexcept;

  const AnalyticSceneInfo& info() const { return info_; }
  const ConvexCore& core() const { return core_; }
  FlatBumpModel flat_model() const { return flat_model_; }

 private:
  bool free_point(const Eigen::Vector3d& p) const noexcept;
  Eigen::Vector3d thesis_flat_projection(const Eigen::Vector3d& t) const noexcept;

  AnalyticSceneInfo info_;
  ConvexCore core_;
  FlatBumpModel flat_model_;
  double plane_z_{0.0};
};

// "exact" or "thesis" (the --flat-model option of the binaries and the demo).
// Throws std::invalid_argument naming the option and the choices.
FlatBumpModel flat_bump_model_from_string(const std::string& s);
std::string to_string(FlatBumpModel m);
// Throws std::invalid_argument unless `model` applies to the scene: the
// thesis's approximation is of a flat end mill against the analytic bump.
void check_flat_bump_model(FlatBumpModel model, const AnalyticSceneInfo& info);

}  // namespace telemill
