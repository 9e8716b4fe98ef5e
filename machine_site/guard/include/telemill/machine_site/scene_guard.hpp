#pragma once
// The machine site's --scene: the same analytic scene name, scene file or
// bare STL the station is given, loaded once into the stencil the path
// monitor checks against and the part guard of the matching kind.

#include <memory>
#include <string>

#include "telemill/core/profile.hpp"
#include "telemill/core/stencil.hpp"
#include "telemill/machine_site/part_guard.hpp"

namespace telemill::machine_site {

struct GuardedScene {
  std::shared_ptr<const Stencil> stencil;  // the station's own stencil of the scene
  std::unique_ptr<PartGuard> guard;        // FCL for a mesh scene, the exact functions for an analytic one
};

// tolerance_mm < 0 takes the guard's default. Throws std::invalid_argument
// (an unknown scene name, a bad tolerance) or std::runtime_error (a scene
// file or STL that does not load), naming what is wrong.
GuardedScene load_guarded_scene(const std::string& scene, const MachineProfile& profile, double tolerance_mm = -1.0);

}  // namespace telemill::machine_site
