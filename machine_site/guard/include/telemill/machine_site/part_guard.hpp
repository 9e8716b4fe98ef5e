#pragma once
// The machine's own check that a setpoint does not drive the tool into the
// part. The operator station only sends moves it proved free, but the
// machine does not trust that: given the scene, it checks every move it is
// about to accept against the part with an implementation of its own
// (FCL on the triangles of a mesh scene, the exact functions of an analytic
// scene) and refuses one that enters it.
//
// A guard shrinks the tool by a tolerance on every side before it checks, so
// that the station's legitimate sliding contact (the tool on the surface to
// within 1e-7 mm) is never refused. resolution_mm() is what it promises in
// return: every move on which the part lies deeper than that inside the tool
// is refused.
//
// Not for the servo cycle: a check walks a bounding-volume tree (tens of
// microseconds) and check_point() of a mesh guard visits every triangle.
// Both are noexcept and allocation-free; call them from one thread at a
// time (a guard keeps its tool shapes as mutable scratch).

#include <cstdint>
#include <limits>
#include <string>
#include <string_view>

#include "telemill/core/frames.hpp"

namespace telemill::machine_site {

enum class GuardHit : std::uint8_t {
  none,
  part,              // the tool's swept volume meets the part (or a fixture)
  plane,             // the tip goes below the tooling-protection plane
  inside_solid,      // a first point with the whole tool inside a solid
  unknown_previous,  // a continuation whose previous point the guard no longer holds
  non_finite,        // a coordinate is NaN or infinite
};
std::string_view to_string(GuardHit h) noexcept;

struct GuardVerdict {
  GuardHit hit{GuardHit::none};
  // How far into the part, mm, where it comes cheaply (the plane, the exact
  // analytic functions); NaN where it does not (FCL's boolean test).
  double depth_mm{std::numeric_limits<double>::quiet_NaN()};

  bool enters() const noexcept { return hit != GuardHit::none; }
  static GuardVerdict free() noexcept { return {}; }
};

class PartGuard {
 public:
  virtual ~PartGuard() = default;
  // The straight move of the tool tip from from_M to to_M (both ends and
  // everything between). from_M is a point the guard passed before.
  virtual GuardVerdict check_move(const MachinePoint& from_M, const MachinePoint& to_M) noexcept = 0;
  // The first point of a stream: the tool standing at p_M.
  virtual GuardVerdict check_point(const MachinePoint& p_M) noexcept = 0;
  // What it checks, with what tool and tolerance, for the startup log.
  virtual std::string describe() const = 0;
  // The tool is shrunk by this on every side, mm.
  virtual double tolerance_mm() const noexcept = 0;
  // A move that puts a point of the part deeper than this inside the tool is
  // refused, mm (the tolerance plus the approximation of the tool's shape).
  virtual double resolution_mm() const noexcept = 0;
};

}  // namespace telemill::machine_site
