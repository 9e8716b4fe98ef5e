#include "telemill/mesh/shapes.hpp"

#include <cmath>
#include <stdexcept>

namespace telemill::mesh {

TriangleMesh uv_sphere(const Eigen::Vector3d& c, double r, int bands, int segments) {
  if (bands < 3 || segments < 3 || !(r > 0.0)) throw std::invalid_argument("uv_sphere: bad parameters");
  TriangleMesh m;
  m.vertices.push_back(c + Eigen::Vector3d(0, 0, r));  // north pole
  for (int i = 1; i < bands; ++i) {
    const double th = M_PI * i / bands;
    for (int j = 0; j < segments; ++j) {
      const double ph = 2.0 * M_PI * j / segments;
      m.vertices.push_back(c +
                           r * Eigen::Vector3d(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)));
    }
  }
  m.vertices.push_back(c - Eigen::Vector3d(0, 0, r));  // south pole
  const auto S = static_cast<std::uint32_t>(segments);
  auto ring = [&](int i, int j) {
    return 1u + static_cast<std::uint32_t>(i - 1) * S + static_cast<std::uint32_t>(j) % S;
  };
  const auto south = static_cast<std::uint32_t>(m.vertices.size() - 1);
  for (int j = 0; j < segments; ++j) m.triangles.push_back({0u, ring(1, j), ring(1, j + 1)});
  for (int i = 1; i < bands - 1; ++i) {
    for (int j = 0; j < segments; ++j) {
      m.triangles.push_back({ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)});
      m.triangles.push_back({ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)});
    }
  }
  for (int j = 0; j < segments; ++j) m.triangles.push_back({ring(bands - 1, j), south, ring(bands - 1, j + 1)});
  return m;
}

TriangleMesh heightfield_solid(double x0, double x1, double y0, double y1, int nx, int ny, double base_z,
                               const std::function<double(double, double)>& height) {
  if (nx < 1 || ny < 1 || !(x1 > x0) || !(y1 > y0)) throw std::invalid_argument("heightfield_solid: bad grid");
  TriangleMesh m;
  const auto NX = static_cast<std::uint32_t>(nx), NY = static_cast<std::uint32_t>(ny);
  auto top = [&](std::uint32_t i, std::uint32_t j) { return j * (NX + 1) + i; };
  for (std::uint32_t j = 0; j <= NY; ++j) {
    for (std::uint32_t i = 0; i <= NX; ++i) {
      const double x = x0 + (x1 - x0) * i / nx, y = y0 + (y1 - y0) * j / ny;
      const double z = height(x, y);
      if (!(z > base_z)) throw std::invalid_argument("heightfield_solid: height must stay above the base");
      m.vertices.emplace_back(x, y, z);
    }
  }
  const auto nb = static_cast<std::uint32_t>(m.vertices.size());
  // Base vertices under the border, in the same (i, j) layout but only the rim is used.
  for (std::uint32_t j = 0; j <= NY; ++j) {
    for (std::uint32_t i = 0; i <= NX; ++i) {
      m.vertices.emplace_back(m.vertices[top(i, j)].x(), m.vertices[top(i, j)].y(), base_z);
    }
  }
  auto bot = [&](std::uint32_t i, std::uint32_t j) { return nb + top(i, j); };
  for (std::uint32_t j = 0; j < NY; ++j) {
    for (std::uint32_t i = 0; i < NX; ++i) {
      m.triangles.push_back({top(i, j), top(i + 1, j), top(i + 1, j + 1)});
      m.triangles.push_back({top(i, j), top(i + 1, j + 1), top(i, j + 1)});
    }
  }
  // Walls (outward), then the floor as a grid too so every edge is shared by two triangles.
  for (std::uint32_t i = 0; i < NX; ++i) {
    m.triangles.push_back({top(i, 0), bot(i, 0), bot(i + 1, 0)});
    m.triangles.push_back({top(i, 0), bot(i + 1, 0), top(i + 1, 0)});
    m.triangles.push_back({top(i, NY), top(i + 1, NY), bot(i + 1, NY)});
    m.triangles.push_back({top(i, NY), bot(i + 1, NY), bot(i, NY)});
  }
  for (std::uint32_t j = 0; j < NY; ++j) {
    m.triangles.push_back({top(0, j), top(0, j + 1), bot(0, j + 1)});
    m.triangles.push_back({top(0, j), bot(0, j + 1), bot(0, j)});
    m.triangles.push_back({top(NX, j), bot(NX, j), bot(NX, j + 1)});
    m.triangles.push_back({top(NX, j), bot(NX, j + 1), top(NX, j + 1)});
  }
  for (std::uint32_t j = 0; j < NY; ++j) {
    for (std::uint32_t i = 0; i < NX; ++i) {
      m.triangles.push_back({bot(i, j), bot(i + 1, j + 1), bot(i + 1, j)});
      m.triangles.push_back({bot(i, j), bot(i, j + 1), bot(i + 1, j + 1)});
    }
  }
  return m;
}

namespace {
double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}
}  // namespace

TriangleMesh extrude_xz(const std::vector<Eigen::Vector2d>& poly, double y0, double y1) {
  const std::size_t n = poly.size();
  if (n < 3 || !(y1 > y0)) throw std::invalid_argument("extrude_xz: bad polygon");
  TriangleMesh m;
  for (const auto& p : poly) m.vertices.emplace_back(p.x(), y0, p.y());
  for (const auto& p : poly) m.vertices.emplace_back(p.x(), y1, p.y());
  const auto N = static_cast<std::uint32_t>(n);
  // Ear clipping of the cap polygon (counter-clockwise in x-z).
  std::vector<std::uint32_t> idx(n);
  for (std::uint32_t i = 0; i < N; ++i) idx[i] = i;
  std::vector<std::array<std::uint32_t, 3>> cap;
  std::size_t guard = 0;
  while (idx.size() > 3 && guard++ < 10 * n * n) {
    bool clipped = false;
    for (std::size_t k = 0; k < idx.size(); ++k) {
      const auto ia = idx[(k + idx.size() - 1) % idx.size()], ib = idx[k], ic = idx[(k + 1) % idx.size()];
      const auto &a = poly[ia], &b = poly[ib], &c = poly[ic];
      if (cross2(b - a, c - b) <= 0.0) continue;  // reflex
      bool empty = true;
      for (auto iq : idx) {
        if (iq == ia || iq == ib || iq == ic) continue;
        const auto& q = poly[iq];
        if (cross2(b - a, q - a) >= 0.0 && cross2(c - b, q - b) >= 0.0 && cross2(a - c, q - c) >= 0.0) empty = false;
      }
      if (!empty) continue;
      cap.push_back({ia, ib, ic});
      idx.erase(idx.begin() + static_cast<std::ptrdiff_t>(k));
      clipped = true;
      break;
    }
    if (!clipped) throw std::invalid_argument("extrude_xz: polygon is not simple or not counter-clockwise");
  }
  cap.push_back({idx[0], idx[1], idx[2]});
  // The y0 cap faces -y: polygon counter-clockwise in (x, z) seen from -y is
  // counter-clockwise for an outward normal -y.
  for (const auto& t : cap) {
    m.triangles.push_back({t[0], t[2], t[1]});
    m.triangles.push_back({t[0] + N, t[1] + N, t[2] + N});
  }
  for (std::uint32_t i = 0; i < N; ++i) {
    const std::uint32_t j = (i + 1) % N;
    m.triangles.push_back({i, j, j + N});
    m.triangles.push_back({i, j + N, i + N});
  }
  if (m.signed_volume_mm3() < 0.0) {
    for (auto& t : m.triangles) std::swap(t[1], t[2]);
  }
  return m;
}

double sphere_chordal_error(const TriangleMesh& s, const Eigen::Vector3d& c, double r) {
  // The deepest point of a face is its point nearest the centre: the foot of
  // the perpendicular when it falls inside, else a point of an edge. Both
  // are bounded by a fine barycentric sampling plus the foot itself.
  double worst = 0.0;
  constexpr int kSub = 16;
  for (const auto& t : s.triangles) {
    const Eigen::Vector3d& a = s.vertices[t[0]];
    const Eigen::Vector3d& b = s.vertices[t[1]];
    const Eigen::Vector3d& d = s.vertices[t[2]];
    for (int i = 0; i <= kSub; ++i) {
      for (int j = 0; i + j <= kSub; ++j) {
        const Eigen::Vector3d p = a + (b - a) * (double(i) / kSub) + (d - a) * (double(j) / kSub);
        worst = std::max(worst, r - (p - c).norm());
      }
    }
    const Eigen::Vector3d n = (b - a).cross(d - a).normalized();
    const Eigen::Vector3d foot = c + n * n.dot(a - c);
    const bool inside = ((b - a).cross(foot - a)).dot(n) >= 0 && ((d - b).cross(foot - b)).dot(n) >= 0 &&
                        ((a - d).cross(foot - d)).dot(n) >= 0;
    if (inside) worst = std::max(worst, r - (foot - c).norm());
  }
  return worst;
}

}  // namespace telemill::mesh
