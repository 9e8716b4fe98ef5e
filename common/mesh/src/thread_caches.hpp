#pragma once
// The caches a querying thread keeps between the queries of a stencil: its
// local set of leaves, its last separation directions, its recent hits and
// its last search's contact normals. Each is tagged with the stencil that
// filled it, so another stencil's entries are never taken for its own; a
// stale entry costs a little and changes no answer. They are per thread so
// that the const queries stay safe to call from several threads at once.
// A thread's first query allocates them (make_thread_caches()), once: a
// thread that never queries a stencil (the link's threads, the recorder)
// holds none.

#include <Eigen/Core>
#include <array>
#include <cstdint>

#include "culls.hpp"

namespace telemill::mesh {

// The local set: the leaves near the tool, gathered by one walk and shared
// by the queries that follow. One analysis step asks a dozen questions
// (first contacts, swept checks, lifts) about moves a step long, and each
// would walk the index from its root, cold, missing the caches. A set holds every leaf whose box comes within
// radius_mm of the real tool standing at the set's centre. A query whose
// moves keep within m of that centre, about triangles closer than t to a
// tool no bigger than the real one (every tool the queries use is a shrunk
// copy of it), can only meet triangles within m + t of the real tool at the
// centre: when m + t <= radius_mm, the set holds all it can meet. The set
// is per thread, so the const queries stay safe to call from several
// threads, and of fixed size, so gathering it never allocates: a larger
// neighbourhood walks the whole index.
constexpr int kLocalCapacity = 2048;
struct LocalSet {
  std::uint64_t owner{0};  // the stencil's id_, 0 for none
  std::array<double, 3> centre{};
  double radius_mm{-1.0};
  int count{0};
  // A walk over the set is running: a query made from inside it (none is,
  // today) must not gather the set again under it.
  bool busy{false};
  std::array<std::uint32_t, kLocalCapacity> leaves{};
};

// Each thread's last separation direction for the triangles it tested,
// direct-mapped by triangle index (the index orders triangles by place, so
// the triangles near the tool rarely share a slot). The same triangles come
// back in every query of a step and of the next steps (the search's passes,
// the swept checks, the lift), and a flat end mill's cold boolean run took
// some 7 GJK iterations on its rim even where it proved a gap of 1e-3 mm.
// A direction's plane is only tried first: a stale one, or one another
// stencil left, costs a support pair and changes no answer. A new stencil (or another one
// asked in between) opens a new generation instead of clearing the slots.
constexpr std::uint32_t kDirectionSlots = 4096;
struct DirectionCache {
  std::uint64_t owner{0};
  std::uint32_t generation{0};
  std::array<std::uint32_t, kDirectionSlots> triangle{};
  std::array<std::uint32_t, kDirectionSlots> written{};  // the generation that wrote the slot
  std::array<std::array<float, 3>, kDirectionSlots> direction{};
};

// Each thread's last triangles a swept query met, latest first. The swept
// queries of a step that meet something (the straight move into the part,
// the chord that dips, a lift too small, the braking path) mostly meet the
// same few facets, and a walk found them only after tens of leaves. A
// boolean query tries them first, but takes only what the tool, shrunk by
// kClearHitMm, still meets: a triangle the tool overlaps that deeply is one
// every cull of the walk lets through (each is an exact lower bound on the
// distance, and the plane culls' guard is that wide too) and every GJK test
// of the walk calls met, so the walk would answer the same. A triangle GJK
// calls met only within its own error (1e-7 mm on the flat hull of a move
// tangent to a face) may be one whose box the walk's exact bounds rule out.
constexpr int kRecentHits = 4;
constexpr double kClearHitMm = 1e-6;
struct RecentHits {
  std::uint64_t owner{0};
  int count{0};
  std::array<std::uint32_t, kRecentHits> triangle{};
};

// Each thread's last search's contact normals, for the braking guard's
// sweeps that follow it: any direction is an exact cull, and these see the
// curve of the surface the tool slides on, where boxes and node slabs see
// little. A stale set, or another stencil's, culls less and changes nothing.
struct LastNormals {
  std::uint64_t owner{0};
  int count{0};
  std::array<std::array<double, 3>, 3> n{};
};

struct ThreadCaches {
  LocalSet local;
  DirectionCache directions;
  RecentHits hits;
  LastNormals last_normals;
};

// This thread's caches, or null before its first query.
extern constinit thread_local ThreadCaches* t_caches;
// Allocates this thread's caches (freed when it ends) and returns them.
ThreadCaches& make_thread_caches() noexcept;

inline ThreadCaches& thread_caches() noexcept {
  ThreadCaches* const c = t_caches;
  return c != nullptr ? *c : make_thread_caches();
}

// This thread's last search's contact normals, if it searched the stencil
// `owner`, as cull axes.
inline CullAxes last_normals(std::uint64_t owner) {
  CullAxes axes;
  if (thread_caches().last_normals.owner != owner) return axes;
  for (int i = 0; i < thread_caches().last_normals.count; ++i) {
    const auto& ni = thread_caches().last_normals.n[static_cast<std::size_t>(i)];
    axes.n[static_cast<std::size_t>(axes.count++)] = Eigen::Vector3d(ni[0], ni[1], ni[2]);
  }
  return axes;
}

// This thread's recent hits, for the stencil `owner`.
inline RecentHits& recent_hits(std::uint64_t owner) {
  RecentHits& recent = thread_caches().hits;
  if (recent.owner != owner) {
    recent.owner = owner;
    recent.count = 0;
  }
  return recent;
}

inline void remember_hit(RecentHits& recent, std::uint32_t triangle) {
  int at = recent.count;
  for (int i = 0; i < recent.count; ++i) {
    if (recent.triangle[static_cast<std::size_t>(i)] == triangle) at = i;
  }
  // The latest first; the oldest falls out.
  for (int i = std::min(at, kRecentHits - 1); i > 0; --i)
    recent.triangle[static_cast<std::size_t>(i)] = recent.triangle[static_cast<std::size_t>(i - 1)];
  recent.triangle[0] = triangle;
  recent.count = std::min(recent.count + (at == recent.count ? 1 : 0), kRecentHits);
}

// A set is gathered this far around the query that asks for it (at least
// twice what that query needs), so that the next queries of the step, and
// of the next steps, still fit (docs/mesh.md has the leaves it gathers).
constexpr double kLocalRadiusMm = 0.15;
// Queries that need more walk the whole index: a braking guard's sweep runs
// up to the stopping distance, half a millimetre or more at speed, and a set
// that large costs more to gather than the walks it saves.
constexpr double kLocalMaxNeedMm = 0.1;
// GJK's answers are trusted to this, so a set keeps this much more.
constexpr double kLocalSlackMm = 1e-6;

}  // namespace telemill::mesh
