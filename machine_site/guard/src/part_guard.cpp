#include "telemill/machine_site/part_guard.hpp"

namespace telemill::machine_site {

std::string_view to_string(GuardHit h) noexcept {
  switch (h) {
    case GuardHit::none: return "free";
    case GuardHit::part: return "enters the part";
    case GuardHit::plane: return "goes below the tooling plane";
    case GuardHit::inside_solid: return "starts inside the part";
    case GuardHit::unknown_previous: return "continues a stream whose last point the guard dropped";
    case GuardHit::non_finite: return "non-finite coordinates";
  }
  return "?";
}

}  // namespace telemill::machine_site
