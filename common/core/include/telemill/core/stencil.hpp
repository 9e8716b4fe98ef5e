#pragma once
// The stencil: the region the tool may not enter, expressed as a
// configuration-space obstacle for the tool tip (the tool's shape is part of
// the stencil). Analytic scenes and triangle meshes both implement it; the
// analysis step sees nothing else.
//
// Every query is const, noexcept and allocation-free: they run in the
// analysis loop. Implementations must be safe to call from one thread at a
// time per instance (no internal mutable caches shared across threads).

#include <memory>
#include <string>

#include "telemill/core/frames.hpp"
#include "telemill/core/status.hpp"

namespace telemill {

class Stencil {
 public:
  virtual ~Stencil() = default;

  // True when the tool with its tip at p_M overlaps the forbidden region
  // (touching the boundary is allowed).
  virtual bool collides(const MachinePoint& p_M) const noexcept = 0;

  // True when any point of the straight move a_M -> b_M collides. A start
  // that itself collides by no more than a stencil's numerical tolerance
  // (where rounding in an earlier sweep can leave a braking step) may be
  // judged with that tolerance, so the tool can move on from it.
  virtual bool sweep_collides(const MachinePoint& a_M, const MachinePoint& b_M) const noexcept = 0;

  // Sliding remediation. from_M is a free position (the previous virtual
  // tool); writes to out_M the free position nearest to target_M that can be
  // reached from from_M without passing through the forbidden region (so a
  // thin wall is never snapped through), and returns ok. When target_M is
  // free and reachable, out_M = target_M. Returns a non-ok status and leaves
  // out_M unchanged only when no such point can be found.
  virtual Status nearest_free(const MachinePoint& from_M, const MachinePoint& target_M,
                              MachinePoint& out_M) const noexcept = 0;

  // Human-readable description, for logs and summaries.
  virtual std::string describe() const = 0;

  // Readies the per-thread state the queries keep (if any), so that no later
  // query on the calling thread allocates: call it on each querying thread
  // before its real-time loop starts.
  virtual void prepare_thread() const noexcept {}
};

// A stencil with nothing in it (free space everywhere).
class EmptyStencil final : public Stencil {
 public:
  bool collides(const MachinePoint&) const noexcept override { return false; }
  bool sweep_collides(const MachinePoint&, const MachinePoint&) const noexcept override { return false; }
  Status nearest_free(const MachinePoint&, const MachinePoint& target_M, MachinePoint& out_M) const noexcept override {
    out_M = target_M;
    return Status::ok;
  }
  std::string describe() const override { return "empty"; }
};

}  // namespace telemill
