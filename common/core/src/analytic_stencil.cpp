#include "telemill/core/analytic_stencil.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace telemill {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Eigen::Vector2d xy(const Eigen::Vector3d& p) {
  return {p.x(), p.y()};
}

// Nearest point of the 2-D footprint of a core (a point, a disk or a
// rectangle) to q.
Eigen::Vector2d footprint_closest(const ConvexCore& c, const Eigen::Vector2d& q) {
  switch (c.kind) {
    case ConvexCore::Kind::half_line_down: return xy(c.apex);
    case ConvexCore::Kind::cylinder_down:
    case ConvexCore::Kind::disk: {
      const Eigen::Vector2d d = q - xy(c.apex);
      const double n = d.norm();
      if (n <= c.core_radius_mm) return q;
      return xy(c.apex) + d * (c.core_radius_mm / n);
    }
    case ConvexCore::Kind::box_down:
      return {std::clamp(q.x(), c.box_min.x(), c.box_max.x()), std::clamp(q.y(), c.box_min.y(), c.box_max.y())};
    case ConvexCore::Kind::none: break;
  }
  return q;
}

// A point q inside the footprint: the nearest point of the footprint's
// boundary pushed `extra` further out, with the outward direction.
Eigen::Vector2d footprint_push_out(const ConvexCore& c, const Eigen::Vector2d& q, double extra) {
  switch (c.kind) {
    case ConvexCore::Kind::half_line_down: return xy(c.apex) + Eigen::Vector2d(extra, 0.0);
    case ConvexCore::Kind::cylinder_down:
    case ConvexCore::Kind::disk: {
      Eigen::Vector2d d = q - xy(c.apex);
      const double n = d.norm();
      const Eigen::Vector2d dir = n > 0.0 ? Eigen::Vector2d(d / n) : Eigen::Vector2d(1.0, 0.0);
      return xy(c.apex) + dir * (c.core_radius_mm + extra);
    }
    case ConvexCore::Kind::box_down: {
      const double dxm = q.x() - c.box_min.x();
      const double dxp = c.box_max.x() - q.x();
      const double dym = q.y() - c.box_min.y();
      const double dyp = c.box_max.y() - q.y();
      const double m = std::min(std::min(dxm, dxp), std::min(dym, dyp));
      if (m == dxm) return {c.box_min.x() - extra, q.y()};
      if (m == dxp) return {c.box_max.x() + extra, q.y()};
      if (m == dym) return {q.x(), c.box_min.y() - extra};
      return {q.x(), c.box_max.y() + extra};
    }
    case ConvexCore::Kind::none: break;
  }
  return q;
}

double core_top_z(const ConvexCore& c) {
  return c.kind == ConvexCore::Kind::box_down ? c.box_max.z() : c.apex.z();
}

}  // namespace

Eigen::Vector3d ConvexCore::closest(const Eigen::Vector3d& p) const noexcept {
  const Eigen::Vector2d k = footprint_closest(*this, xy(p));
  const double top = core_top_z(*this);
  const double z = kind == Kind::disk ? apex.z() : std::min(p.z(), top);
  return {k.x(), k.y(), z};
}

bool ConvexCore::inside(const Eigen::Vector3d& p) const noexcept {
  if (kind == Kind::none) return false;
  return (p - closest(p)).squaredNorm() < rho_mm * rho_mm;
}

Eigen::Vector3d ConvexCore::project_out(const Eigen::Vector3d& p) const noexcept {
  const Eigen::Vector3d k = closest(p);
  const Eigen::Vector3d v = p - k;
  const double n = v.norm();
  const double out = rho_mm + kProjectionMargin_mm;
  if (n > 0.0) return k + v * (out / n);
  // p lies in the core itself: leave through the nearer of the side and the top.
  const double top = core_top_z(*this);
  const double up_cost = (kind == Kind::disk ? 0.0 : top - p.z()) + out;
  const Eigen::Vector2d side = footprint_push_out(*this, xy(p), out);
  const double side_cost = (side - xy(p)).norm();
  if (side_cost <= up_cost) return {side.x(), side.y(), p.z()};
  return {p.x(), p.y(), top + out};
}

Eigen::Vector3d ConvexCore::normal(const Eigen::Vector3d& p) const noexcept {
  const Eigen::Vector3d v = p - closest(p);
  const double n = v.norm();
  if (n > 0.0) return v / n;
  const Eigen::Vector3d q = project_out(p) - p;
  const double m = q.norm();
  return m > 0.0 ? Eigen::Vector3d(q / m) : Eigen::Vector3d::UnitZ();
}

bool ConvexCore::segment_enters(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const noexcept {
  if (kind == Kind::none) return false;
  const Eigen::Vector3d d = b - a;
  // f(t) = dist(a + t d, K) is convex, and outside K its derivative is
  // n . d with n the unit vector from the nearest core point. The move enters
  // O iff min f < rho.
  auto eval = [&](double t, double& f, double& g) {
    const Eigen::Vector3d p = a + d * t;
    const Eigen::Vector3d v = p - closest(p);
    f = v.norm();
    g = f > 0.0 ? v.dot(d) / f : 0.0;
  };
  double f_lo, g_lo, f_hi, g_hi;
  eval(0.0, f_lo, g_lo);
  if (f_lo < rho_mm) return true;
  eval(1.0, f_hi, g_hi);
  if (f_hi < rho_mm) return true;
  if (g_lo >= 0.0 || g_hi <= 0.0) return false;  // the minimum is at an end
  // The 1-Lipschitz bound settles moves that pass far away at once.
  if (0.5 * (f_lo + f_hi - d.norm()) >= rho_mm) return false;
  double lo = 0.0, hi = 1.0;
  for (int it = 0; it < 64; ++it) {
    // Both tangents bound a convex function from below: where they cross is
    // a lower bound of the minimum over [lo, hi], and the next probe.
    const double denom = g_lo - g_hi;  // < 0
    double t = (f_hi - f_lo + g_lo * lo - g_hi * hi) / denom;
    const double bound = f_lo + g_lo * (t - lo);
    if (bound >= rho_mm) return false;
    const double w = hi - lo;
    t = std::clamp(t, lo + 0.05 * w, hi - 0.05 * w);
    double f, g;
    eval(t, f, g);
    if (f < rho_mm) return true;
    if (g < 0.0) {
      lo = t;
      f_lo = f;
      g_lo = g;
    } else if (g > 0.0) {
      hi = t;
      f_hi = f;
      g_hi = g;
    } else {
      return false;  // t is the minimum and it is >= rho
    }
    if (w < 1e-15) break;
  }
  return std::min(f_lo, f_hi) < rho_mm;
}

bool ConvexCore::slice_project_out(double z, const Eigen::Vector2d& q, Eigen::Vector2d& out) const noexcept {
  if (kind == Kind::none) return false;
  const double dz = kind == Kind::disk ? std::abs(z - apex.z()) : std::max(0.0, z - core_top_z(*this));
  if (dz >= rho_mm) return false;
  const double rs = std::sqrt(rho_mm * rho_mm - dz * dz) + kProjectionMargin_mm;
  const Eigen::Vector2d k = footprint_closest(*this, q);
  const Eigen::Vector2d v = q - k;
  const double n = v.norm();
  if (n > 0.0) {
    out = k + v * (rs / n);
  } else {
    out = footprint_push_out(*this, q, rs);
  }
  return true;
}

AnalyticStencil::AnalyticStencil(const AnalyticSceneInfo& info, FlatBumpModel flat_model)
    : info_(info), flat_model_(flat_model), plane_z_(info.plane_z_mm) {
  const double r = info.tool.radius_mm;
  if (!std::isfinite(r) || r <= 0.0) {
    throw std::invalid_argument("scene '" + info.name + "': tool.radius_mm must be finite and > 0");
  }
  if (!std::isfinite(info.plane_z_mm)) {
    throw std::invalid_argument("scene '" + info.name + "': plane_z_mm must be finite");
  }
  if (info.has_sphere && info.has_wall) {
    throw std::invalid_argument("scene '" + info.name + "': a scene holds a sphere or a wall, not both");
  }
  if (info.has_sphere) {
    const double R = info.sphere_radius_mm;
    if (!std::isfinite(R) || R <= 0.0 || !info.sphere_centre_M.all_finite()) {
      throw std::invalid_argument("scene '" + info.name + "': sphere centre/radius must be finite, radius > 0");
    }
    const Eigen::Vector3d c = info.sphere_centre_M.v;
    switch (info.tool.kind) {
      case ToolKind::ball:
        core_.kind = ConvexCore::Kind::half_line_down;
        core_.apex = c - Eigen::Vector3d(0.0, 0.0, r);
        core_.rho_mm = R + r;
        break;
      case ToolKind::flat:
        core_.kind = flat_model == FlatBumpModel::exact ? ConvexCore::Kind::cylinder_down : ConvexCore::Kind::disk;
        core_.apex = c;
        core_.core_radius_mm = r;
        core_.rho_mm = R;
        break;
      case ToolKind::bull_nose:
        throw std::invalid_argument("scene '" + info.name + "': bull-nose tools are not supported analytically");
    }
  }
  if (info.has_wall) {
    if (info.tool.kind != ToolKind::ball) {
      throw std::invalid_argument("scene '" + info.name + "': the wall scene needs a ball end mill");
    }
    const Eigen::Vector3d lo = info.wall_min_M.v;
    const Eigen::Vector3d hi = info.wall_max_M.v;
    if (!lo.allFinite() || !hi.allFinite() || !(lo.array() < hi.array()).all()) {
      throw std::invalid_argument("scene '" + info.name + "': wall_min_M must be below wall_max_M on every axis");
    }
    core_.kind = ConvexCore::Kind::box_down;
    core_.box_min = lo;
    core_.box_max = Eigen::Vector3d(hi.x(), hi.y(), hi.z() - r);
    core_.rho_mm = r;
  }
}

bool AnalyticStencil::free_point(const Eigen::Vector3d& p) const noexcept {
  return p.z() >= plane_z_ && !core_.inside(p);
}

bool AnalyticStencil::collides(const MachinePoint& p_M) const noexcept {
  return !free_point(p_M.v);
}

bool AnalyticStencil::sweep_collides(const MachinePoint& a_M, const MachinePoint& b_M) const noexcept {
  // The plane is a half-space: a straight move stays above it iff both ends do.
  if (a_M.z() < plane_z_ || b_M.z() < plane_z_) return true;
  return core_.segment_enters(a_M.v, b_M.v);
}

Eigen::Vector3d AnalyticStencil::project_free(const Eigen::Vector3d& t) const noexcept {
  if (free_point(t)) return t;
  // Free space is the complement of two convex sets (below the plane, the
  // obstacle). Its nearest point lies on the plane, on the obstacle, or on
  // the crease where they meet: try all three and keep the nearest free one.
  Eigen::Vector3d best = t;
  double best_d2 = kInf;
  auto consider = [&](const Eigen::Vector3d& c) {
    if (!free_point(c)) return;
    const double d2 = (c - t).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best = c;
    }
  };
  consider(Eigen::Vector3d(t.x(), t.y(), std::max(t.z(), plane_z_)));
  if (core_.kind != ConvexCore::Kind::none) {
    consider(core_.project_out(t));
    Eigen::Vector2d c2;
    if (core_.slice_project_out(plane_z_, xy(t), c2)) consider(Eigen::Vector3d(c2.x(), c2.y(), plane_z_));
  }
  if (best_d2 == kInf) {
    // Cannot happen for these scenes (the point straight above the obstacle
    // is always free); stay total anyway.
    const double top = core_.kind == ConvexCore::Kind::none ? plane_z_ : core_top_z(core_) + core_.rho_mm;
    best = Eigen::Vector3d(t.x(), t.y(), std::max(top, plane_z_) + kProjectionMargin_mm);
  }
  return best;
}

Eigen::Vector3d AnalyticStencil::thesis_flat_projection(const Eigen::Vector3d& t) const noexcept {
  // Appendix B.2: clamp to the plane, then work in the horizontal slice at
  // the tip's height. Over the peak (axes closer than the tool radius) the
  // correction is vertical, elsewhere horizontal onto the slice circle grown
  // by the tool radius.
  Eigen::Vector3d p(t.x(), t.y(), std::max(t.z(), plane_z_));
  if (!core_.inside(p)) return p;
  const Eigen::Vector3d c = core_.apex;
  const double R = core_.rho_mm;
  const double r = core_.core_radius_mm;
  const Eigen::Vector2d d = xy(p) - xy(c);
  const double dn = d.norm();
  if (dn < r) return {p.x(), p.y(), c.z() + R + kProjectionMargin_mm};
  const double dz = p.z() - c.z();
  const double slice = std::sqrt(std::max(0.0, R * R - dz * dz));
  const Eigen::Vector2d q = xy(c) + d * ((slice + r + kProjectionMargin_mm) / dn);
  return {q.x(), q.y(), p.z()};
}

Status AnalyticStencil::nearest_free(const MachinePoint& from_M, const MachinePoint& target_M,
                                     MachinePoint& out_M) const noexcept {
  if (!from_M.all_finite() || !target_M.all_finite()) return Status::non_finite_input;
  const Eigen::Vector3d from = from_M.v;
  const Eigen::Vector3d target = target_M.v;
  Eigen::Vector3d q = project_free(target);
  if (flat_model_ == FlatBumpModel::thesis_approx && core_.kind == ConvexCore::Kind::disk) {
    const Eigen::Vector3d a = thesis_flat_projection(target);
    if (free_point(a)) q = a;
  }
  if (!sweep_collides(from_M, MachinePoint(q))) {
    out_M = MachinePoint(q);
    return Status::ok;
  }
  if (!free_point(from)) return Status::infeasible;

  // The nearest free point hides behind the obstacle as seen from `from`
  // (a thin wall, or a chord of a convex surface). Find where the straight
  // move toward the target first touches the obstacle: the distance to the
  // core is convex along the move, so Newton's method from the start point
  // approaches the first contact monotonically from the free side.
  const Eigen::Vector3d d = target - from;
  double t = 0.0;
  for (int it = 0; it < 40; ++it) {
    const Eigen::Vector3d p = from + d * t;
    const Eigen::Vector3d k = core_.closest(p);
    const Eigen::Vector3d v = p - k;
    const double dist = v.norm();
    const double f = dist - core_.rho_mm;
    if (f <= 1e-12 || dist <= 0.0) break;
    const double slope = v.dot(d) / dist;
    if (slope >= 0.0) break;
    const double next = t - f / slope;
    if (next >= 1.0 || next <= t) break;
    t = next;
  }
  Eigen::Vector3d contact = from + d * t;
  // Newton stays on the free side in exact arithmetic; back off if rounding
  // did not.
  for (int it = 0; it < 60 && (!free_point(contact) || sweep_collides(from_M, MachinePoint(contact))); ++it) {
    t *= 0.5;
    contact = from + d * t;
  }
  if (!free_point(contact) || sweep_collides(from_M, MachinePoint(contact))) contact = from;

  // Slide: the supporting plane of the convex obstacle at the contact point
  // bounds what `from` can see there; project the target onto that
  // half-space (zero-friction contact), then onto free space (plane, crease).
  const Eigen::Vector3d n = core_.normal(contact);
  Eigen::Vector3d slid = target;
  const double h = n.dot(slid - contact) - kProjectionMargin_mm;
  if (h < 0.0) slid -= n * h;
  slid = project_free(slid);
  if (!sweep_collides(from_M, MachinePoint(slid))) {
    out_M = MachinePoint(slid);
    return Status::ok;
  }
  out_M = MachinePoint(contact);
  return Status::ok;
}

std::string AnalyticStencil::describe() const {
  std::ostringstream os;
  os << "analytic scene '" << info_.name << "': plane z=" << info_.plane_z_mm << " mm";
  if (info_.has_sphere) {
    os << ", sphere r=" << info_.sphere_radius_mm << " mm at (" << info_.sphere_centre_M.x() << ", "
       << info_.sphere_centre_M.y() << ", " << info_.sphere_centre_M.z() << ")";
  }
  if (info_.has_wall) {
    os << ", wall [" << info_.wall_min_M.x() << ", " << info_.wall_max_M.x() << "] x [" << info_.wall_min_M.y() << ", "
       << info_.wall_max_M.y() << "] x [" << info_.wall_min_M.z() << ", " << info_.wall_max_M.z() << "]";
  }
  os << ", "
     << (info_.tool.kind == ToolKind::ball   ? "ball"
         : info_.tool.kind == ToolKind::flat ? "flat"
                                             : "bull-nose")
     << " end mill r=" << info_.tool.radius_mm << " mm";
  if (flat_model_ == FlatBumpModel::thesis_approx) os << " (thesis approximation)";
  return os.str();
}

FlatBumpModel flat_bump_model_from_string(const std::string& s) {
  if (s == "exact") return FlatBumpModel::exact;
  if (s == "thesis") return FlatBumpModel::thesis_approx;
  throw std::invalid_argument("--flat-model: '" + s + "': must be 'exact' or 'thesis'");
}

std::string to_string(FlatBumpModel m) {
  return m == FlatBumpModel::thesis_approx ? "thesis" : "exact";
}

void check_flat_bump_model(FlatBumpModel model, const AnalyticSceneInfo& info) {
  if (model == FlatBumpModel::exact) return;
  if (info.tool.kind != ToolKind::flat || !info.has_sphere) {
    throw std::invalid_argument(
        "--flat-model thesis: Appendix B.2 approximates a flat end mill on the bump "
        "(scene bump-flat); scene '" +
        info.name + "' has " + (info.has_sphere ? "no flat end mill" : "no bump"));
  }
}

}  // namespace telemill
