#pragma once
// Switches for tests only: parts of the stencil's tuning that tests turn
// off to show what each changes (no answer, for those that only save work)
// or to compare an exact test with GJK's. Production code never includes
// this header: every stencil it builds has every part on.

#include <memory>
#include <string>
#include <vector>

#include "telemill/mesh/mesh_stencil.hpp"

namespace telemill::mesh {

struct StencilTuning {
  // Cull by planes (node slabs, triangle planes, contact normals) beside the
  // boxes. Changes no answer.
  bool plane_culls{true};
  // Let the queries of one analysis step share one walk of the index: the
  // leaves near the tool, kept per thread and reused while a query's moves
  // stay inside them. Changes no answer.
  bool local_sets{true};
  // Try first, in each boolean GJK test on a triangle, the plane of the
  // separation direction this thread's last test on it left (a bull-nose
  // tool's tests that the plane does not decide). Changes no answer.
  bool warm_directions{true};
  // Try first, in each boolean swept query, the triangles this thread's
  // recent swept queries met. Changes no answer.
  bool recent_hits{true};
  // Test the lifts of a search's end on the triangles one walk gathered for
  // the largest lift tried, instead of walking the index for each. Changes
  // no answer.
  bool near_lifts{true};
  // Decide a flat end mill's boolean tests in the plane (cylinder_within),
  // and a bull-nose tool's where they can be. The plane's answer is exact,
  // GJK's good to 1e-9 mm (some 1e-7 on a rim, or on the flat hull of a
  // move tangent to a face): the two part only where a distance lies that
  // near a threshold.
  bool exact_cylinders{true};
  // Measure a flat end mill's distances in the first-contact search's
  // advancement in closed form (cylinder_triangle_distance). A stop then
  // lands where GJK's would only to within GJK's error, so answers differ
  // by roundings, and a search's later passes may take other ways from
  // there.
  bool exact_distances{true};
};

std::unique_ptr<MeshStencil> make_tuned_stencil(std::vector<Triangle> triangles, const ToolModel& tool,
                                                double plane_z_mm, std::string description,
                                                const StencilTuning& tuning);
// The same for closed solids and a tool shape, as the public constructor.
std::unique_ptr<MeshStencil> make_tuned_stencil(const std::vector<TriangleMesh>& bodies, const ToolShape& tool,
                                                double plane_z_mm, std::string description,
                                                const StencilTuning& tuning);

}  // namespace telemill::mesh
