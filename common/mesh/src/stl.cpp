// STL reading, welding, validation and writing.
#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <numeric>
#include <sstream>

#include "telemill/mesh/triangle_mesh.hpp"

namespace telemill::mesh {
namespace {

[[noreturn]] void fail(const std::string& name, const std::string& what) {
  throw MeshError(name + ": " + what);
}

std::uint32_t read_u32_le(const char* p) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<std::uint8_t>(p[i]);
  return v;
}

float read_f32_le(const char* p) {
  return std::bit_cast<float>(read_u32_le(p));
}

// Welds a triangle soup (3 corners per triangle) into an indexed mesh.
// Sorting instead of hashing: deterministic and fast on millions of corners.
TriangleMesh weld(const std::vector<Eigen::Vector3d>& corners) {
  const std::size_t n = corners.size();
  std::vector<std::uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  auto less = [&](std::uint32_t a, std::uint32_t b) {
    const auto& p = corners[a];
    const auto& q = corners[b];
    if (p.x() != q.x()) return p.x() < q.x();
    if (p.y() != q.y()) return p.y() < q.y();
    return p.z() < q.z();
  };
  std::sort(order.begin(), order.end(), less);
  TriangleMesh m;
  std::vector<std::uint32_t> index_of(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (i == 0 || corners[order[i]] != corners[order[i - 1]]) {
      m.vertices.push_back(corners[order[i]]);
    }
    index_of[order[i]] = static_cast<std::uint32_t>(m.vertices.size() - 1);
  }
  m.triangles.resize(n / 3);
  for (std::size_t t = 0; t < n / 3; ++t) {
    m.triangles[t] = {index_of[3 * t], index_of[3 * t + 1], index_of[3 * t + 2]};
  }
  return m;
}

void check_finite(const std::vector<Eigen::Vector3d>& corners, const std::string& name) {
  for (std::size_t i = 0; i < corners.size(); ++i) {
    if (!corners[i].allFinite()) {
      fail(name, "triangle " + std::to_string(i / 3) + " has a non-finite coordinate (NaN or infinity)");
    }
  }
}

TriangleMesh parse_binary(std::string_view bytes, const std::string& name) {
  const std::uint32_t n = read_u32_le(bytes.data() + 80);
  std::vector<Eigen::Vector3d> corners;
  corners.reserve(std::size_t{n} * 3);
  for (std::uint32_t t = 0; t < n; ++t) {
    const char* rec = bytes.data() + 84 + std::size_t{t} * 50;
    for (int c = 0; c < 3; ++c) {
      const char* v = rec + 12 + 12 * c;
      corners.emplace_back(static_cast<double>(read_f32_le(v)), static_cast<double>(read_f32_le(v + 4)),
                           static_cast<double>(read_f32_le(v + 8)));
    }
  }
  check_finite(corners, name);
  return weld(corners);
}

// A small tokenizer over the ASCII text that tracks line numbers for errors.
class Tokens {
 public:
  Tokens(std::string_view text, const std::string& name) : text_(text), name_(name) {}

  bool next(std::string_view& tok) {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ >= text_.size()) return false;
    const std::size_t start = pos_;
    while (pos_ < text_.size() && !std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
    tok = text_.substr(start, pos_ - start);
    return true;
  }

  std::string_view expect_any(const char* what) {
    std::string_view tok;
    if (!next(tok))
      fail(name_, "truncated ASCII STL: expected " + std::string(what) + " at line " + std::to_string(line_));
    return tok;
  }

  void expect(std::string_view word) {
    const auto tok = expect_any(std::string(word).c_str());
    if (tok != word) {
      fail(name_, "line " + std::to_string(line_) + ": expected '" + std::string(word) + "', found '" +
                      std::string(tok.substr(0, 40)) + "'");
    }
  }

  double number(std::size_t triangle) {
    const auto tok = expect_any("a number");
    double v = 0.0;
    const char* first = tok.data();
    const char* last = tok.data() + tok.size();
    if (!tok.empty() && *first == '+') ++first;
    const auto res = std::from_chars(first, last, v);
    if (res.ec == std::errc::result_out_of_range) {
      fail(name_, "triangle " + std::to_string(triangle) + " has a non-finite coordinate (out of range) at line " +
                      std::to_string(line_));
    }
    if (res.ec != std::errc() || res.ptr != last) {
      fail(name_, "line " + std::to_string(line_) + ": '" + std::string(tok.substr(0, 40)) + "' is not a number");
    }
    return v;
  }

  int line() const { return line_; }

 private:
  std::string_view text_;
  const std::string& name_;
  std::size_t pos_{0};
  int line_{1};
};

TriangleMesh parse_ascii(std::string_view text, const std::string& name) {
  Tokens tk(text, name);
  tk.expect("solid");
  std::vector<Eigen::Vector3d> corners;
  std::string_view tok;
  // The solid's name runs to the end of its line; skip words until "facet"/"endsolid".
  while (true) {
    if (!tk.next(tok)) fail(name, "truncated ASCII STL: no 'endsolid'");
    if (tok == "facet" || tok == "endsolid") break;
  }
  while (tok == "facet") {
    const std::size_t t = corners.size() / 3;
    tk.expect("normal");
    for (int i = 0; i < 3; ++i) (void)tk.number(t);  // normals are recomputed from the winding
    tk.expect("outer");
    tk.expect("loop");
    for (int c = 0; c < 3; ++c) {
      tk.expect("vertex");
      const double x = tk.number(t);
      const double y = tk.number(t);
      const double z = tk.number(t);
      corners.emplace_back(x, y, z);
    }
    tk.expect("endloop");
    tk.expect("endfacet");
    if (!tk.next(tok)) fail(name, "truncated ASCII STL: no 'endsolid' after triangle " + std::to_string(t));
  }
  if (tok != "endsolid") {
    fail(name, "line " + std::to_string(tk.line()) + ": expected 'facet' or 'endsolid', found '" +
                   std::string(tok.substr(0, 40)) + "'");
  }
  check_finite(corners, name);
  return weld(corners);
}

bool starts_with_solid(std::string_view bytes) {
  std::size_t i = 0;
  while (i < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[i]))) ++i;
  return bytes.substr(i, 5) == "solid";
}

}  // namespace

Eigen::Vector3d TriangleMesh::min_corner() const {
  Eigen::Vector3d m = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  for (const auto& v : vertices) m = m.cwiseMin(v);
  return m;
}

Eigen::Vector3d TriangleMesh::max_corner() const {
  Eigen::Vector3d m = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  for (const auto& v : vertices) m = m.cwiseMax(v);
  return m;
}

double TriangleMesh::signed_volume_mm3() const {
  // Divergence theorem about the centroid of the box, for less cancellation.
  const Eigen::Vector3d o =
      vertices.empty() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(0.5 * (min_corner() + max_corner()));
  double six_v = 0.0;
  for (const auto& t : triangles) {
    six_v += (vertices[t[0]] - o).dot((vertices[t[1]] - o).cross(vertices[t[2]] - o));
  }
  return six_v / 6.0;
}

TriangleMesh parse_stl(std::string_view bytes, const std::string& name, StlFormat* format) {
  if (bytes.size() >= 84) {
    const std::uint64_t n = read_u32_le(bytes.data() + 80);
    if (bytes.size() == 84 + 50 * n) {
      if (format) *format = StlFormat::binary;
      if (n == 0) fail(name, "binary STL with no triangles");
      return parse_binary(bytes, name);
    }
  }
  if (starts_with_solid(bytes)) {
    if (format) *format = StlFormat::ascii;
    auto m = parse_ascii(bytes, name);
    if (m.triangles.empty()) fail(name, "ASCII STL with no triangles");
    return m;
  }
  if (bytes.size() < 84) {
    fail(name, "truncated STL: " + std::to_string(bytes.size()) +
                   " bytes is shorter than a binary header (84 bytes) and the file does not start with 'solid'");
  }
  const std::uint64_t n = read_u32_le(bytes.data() + 80);
  fail(name, "truncated or malformed binary STL: the header announces " + std::to_string(n) + " triangles (" +
                 std::to_string(84 + 50 * n) + " bytes) but the file has " + std::to_string(bytes.size()) + " bytes");
}

TriangleMesh read_stl(const std::filesystem::path& file, StlFormat* format) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw MeshError(file.string() + ": cannot open STL file");
  std::ostringstream ss;
  ss << in.rdbuf();
  const std::string bytes = ss.str();
  return parse_stl(bytes, file.string(), format);
}

void validate_solid(const TriangleMesh& m, const std::string& name) {
  if (m.triangles.empty()) fail(name, "mesh has no triangles");
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    if (!m.vertices[i].allFinite()) fail(name, "vertex " + std::to_string(i) + " is not finite");
  }
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    const auto& tri = m.triangles[t];
    for (auto idx : tri) {
      if (idx >= m.vertices.size()) fail(name, "triangle " + std::to_string(t) + " refers to a missing vertex");
    }
    const Eigen::Vector3d& a = m.vertices[tri[0]];
    const Eigen::Vector3d& b = m.vertices[tri[1]];
    const Eigen::Vector3d& c = m.vertices[tri[2]];
    const double longest2 = std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
    const double area2 = (b - a).cross(c - a).norm();
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[2] == tri[0] || area2 <= 1e-10 * longest2 || longest2 == 0.0) {
      fail(name, "triangle " + std::to_string(t) + " is degenerate (zero area: repeated or collinear corners)");
    }
  }
  struct Edge {
    std::uint32_t lo, hi, tri;
    bool forward;
  };
  std::vector<Edge> edges;
  edges.reserve(m.triangles.size() * 3);
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    const auto& tri = m.triangles[t];
    for (int e = 0; e < 3; ++e) {
      const std::uint32_t a = tri[static_cast<std::size_t>(e)];
      const std::uint32_t b = tri[static_cast<std::size_t>((e + 1) % 3)];
      edges.push_back({std::min(a, b), std::max(a, b), static_cast<std::uint32_t>(t), a < b});
    }
  }
  std::sort(edges.begin(), edges.end(), [](const Edge& x, const Edge& y) {
    if (x.lo != y.lo) return x.lo < y.lo;
    if (x.hi != y.hi) return x.hi < y.hi;
    return x.tri < y.tri;
  });
  auto edge_name = [&](const Edge& e) {
    return "edge " + std::to_string(e.lo) + "-" + std::to_string(e.hi) + " (of triangle " + std::to_string(e.tri) + ")";
  };
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j].lo == edges[i].lo && edges[j].hi == edges[i].hi) ++j;
    const std::size_t count = j - i;
    if (count == 1)
      fail(name, "open mesh: " + edge_name(edges[i]) + " belongs to one triangle only (a hole in the surface)");
    if (count > 2) {
      fail(name, "non-manifold mesh: " + edge_name(edges[i]) + " is shared by " + std::to_string(count) + " triangles");
    }
    if (edges[i].forward == edges[i + 1].forward) {
      fail(name, "inconsistent winding: triangles " + std::to_string(edges[i].tri) + " and " +
                     std::to_string(edges[i + 1].tri) + " traverse " + edge_name(edges[i]) +
                     " in the same direction (a flipped triangle)");
    }
    i = j;
  }
  const double vol = m.signed_volume_mm3();
  const Eigen::Vector3d ext = m.max_corner() - m.min_corner();
  if (vol < 0.0) {
    fail(name, "inverted mesh: the triangles face inward (signed volume " + std::to_string(vol) + " mm^3)");
  }
  if (!(vol > 1e-12 * ext.prod()))
    fail(name, "mesh encloses no volume (signed volume " + std::to_string(vol) + " mm^3)");
}

TriangleMesh load_solid_stl(const std::filesystem::path& file) {
  auto m = read_stl(file);
  validate_solid(m, file.string());
  return m;
}

namespace {
void put_u32(std::string& s, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
}
void put_f32(std::string& s, double v) {
  put_u32(s, std::bit_cast<std::uint32_t>(static_cast<float>(v)));
}
Eigen::Vector3d unit_normal(const TriangleMesh& m, const std::array<std::uint32_t, 3>& t) {
  const Eigen::Vector3d n = (m.vertices[t[1]] - m.vertices[t[0]]).cross(m.vertices[t[2]] - m.vertices[t[0]]);
  const double len = n.norm();
  return len > 0.0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
}
}  // namespace

std::string to_binary_stl(const TriangleMesh& m, std::string_view header) {
  std::string s(80, ' ');
  std::memcpy(s.data(), header.data(), std::min<std::size_t>(header.size(), 80));
  s.reserve(84 + 50 * m.triangles.size());
  put_u32(s, static_cast<std::uint32_t>(m.triangles.size()));
  for (const auto& t : m.triangles) {
    const Eigen::Vector3d n = unit_normal(m, t);
    for (int i = 0; i < 3; ++i) put_f32(s, n[i]);
    for (auto idx : t) {
      for (int i = 0; i < 3; ++i) put_f32(s, m.vertices[idx][i]);
    }
    s.push_back('\0');
    s.push_back('\0');
  }
  return s;
}

std::string to_ascii_stl(const TriangleMesh& m, std::string_view name) {
  std::ostringstream o;
  o.precision(17);
  o << "solid " << name << "\n";
  for (const auto& t : m.triangles) {
    const Eigen::Vector3d n = unit_normal(m, t);
    o << "  facet normal " << n.x() << ' ' << n.y() << ' ' << n.z() << "\n    outer loop\n";
    for (auto idx : t) {
      const auto& v = m.vertices[idx];
      o << "      vertex " << v.x() << ' ' << v.y() << ' ' << v.z() << "\n";
    }
    o << "    endloop\n  endfacet\n";
  }
  o << "endsolid " << name << "\n";
  return o.str();
}

void write_binary_stl(const TriangleMesh& m, const std::filesystem::path& file) {
  std::ofstream out(file, std::ios::binary);
  if (!out) throw MeshError(file.string() + ": cannot write STL file");
  const auto s = to_binary_stl(m);
  out.write(s.data(), static_cast<std::streamsize>(s.size()));
  if (!out) throw MeshError(file.string() + ": write failed");
}

}  // namespace telemill::mesh
