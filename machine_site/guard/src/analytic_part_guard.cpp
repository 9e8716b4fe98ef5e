#include "telemill/machine_site/analytic_part_guard.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace telemill::machine_site {

namespace {

// Smallest distance from the move a -> b to the core: the distance is convex
// along a straight move, so a golden-section search finds it. Only run for
// a refused move, to report how deep it went.
double min_core_distance(const ConvexCore& c, const Eigen::Vector3d& a, const Eigen::Vector3d& b) noexcept {
  const Eigen::Vector3d d = b - a;
  auto f = [&](double t) { return c.distance(a + d * t); };
  constexpr double kInvPhi = 0.6180339887498949;
  double lo = 0.0, hi = 1.0;
  double x1 = hi - kInvPhi * (hi - lo), x2 = lo + kInvPhi * (hi - lo);
  double f1 = f(x1), f2 = f(x2);
  for (int it = 0; it < 80 && hi - lo > 1e-12; ++it) {
    if (f1 < f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - kInvPhi * (hi - lo);
      f1 = f(x1);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + kInvPhi * (hi - lo);
      f2 = f(x2);
    }
  }
  return std::min({f(0.0), f(1.0), f1, f2});
}

}  // namespace

AnalyticPartGuard::AnalyticPartGuard(const AnalyticSceneInfo& info, double tolerance_mm)
    : info_(info), core_(AnalyticStencil(info).core()), shrunk_(core_), tol_mm_(tolerance_mm) {
  if (!std::isfinite(tolerance_mm) || tolerance_mm < 0.0 || tolerance_mm >= 1.0) {
    throw std::invalid_argument("part guard: tolerance_mm must be in [0, 1) mm, got " + std::to_string(tolerance_mm));
  }
  shrunk_.rho_mm = std::max(0.0, core_.rho_mm - tolerance_mm);
}

GuardVerdict AnalyticPartGuard::check_move(const MachinePoint& from_M, const MachinePoint& to_M) noexcept {
  if (!from_M.all_finite() || !to_M.all_finite()) return {GuardHit::non_finite, 0.0};
  // The plane is a half-space: a straight move stays above it iff both ends do.
  const double low_z = std::min(from_M.z(), to_M.z());
  if (low_z < info_.plane_z_mm - tol_mm_) return {GuardHit::plane, info_.plane_z_mm - low_z};
  if (shrunk_.segment_enters(from_M.v, to_M.v)) {
    return {GuardHit::part, core_.rho_mm - min_core_distance(core_, from_M.v, to_M.v)};
  }
  return GuardVerdict::free();
}

GuardVerdict AnalyticPartGuard::check_point(const MachinePoint& p_M) noexcept {
  return check_move(p_M, p_M);
}

std::string AnalyticPartGuard::describe() const {
  std::ostringstream os;
  os << AnalyticStencil(info_).describe() << "; exact obstacle, tool shrunk by " << tol_mm_ << " mm";
  return os.str();
}

}  // namespace telemill::machine_site
