// STL reading and validation: both formats, and every kind of bad file
// gives an error naming the file and the fault.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "telemill/mesh/scene_file.hpp"
#include "telemill/mesh/shapes.hpp"
#include "telemill/mesh/triangle_mesh.hpp"

namespace tmm = telemill::mesh;

namespace {

std::string error_of(const std::string& bytes, bool validate = true) {
  try {
    auto m = tmm::parse_stl(bytes, "part.stl");
    if (validate) tmm::validate_solid(m, "part.stl");
  } catch (const tmm::MeshError& e) {
    return e.what();
  }
  return "";
}

tmm::TriangleMesh cube() {
  return tmm::box_mesh({0, 0, 0}, {10, 20, 5});
}

}  // namespace

TEST(Stl, BinaryAndAsciiRoundTrip) {
  const auto m = cube();
  tmm::StlFormat f{};
  const auto b = tmm::parse_stl(tmm::to_binary_stl(m), "b.stl", &f);
  EXPECT_EQ(f, tmm::StlFormat::binary);
  EXPECT_EQ(b.size(), 12u);
  EXPECT_EQ(b.vertices.size(), 8u);  // welded
  EXPECT_NEAR(b.signed_volume_mm3(), 1000.0, 1e-9);
  const auto a = tmm::parse_stl(tmm::to_ascii_stl(m), "a.stl", &f);
  EXPECT_EQ(f, tmm::StlFormat::ascii);
  EXPECT_EQ(a.size(), 12u);
  EXPECT_NO_THROW(tmm::validate_solid(a, "a.stl"));
  EXPECT_NO_THROW(tmm::validate_solid(b, "b.stl"));
}

TEST(Stl, BinaryWhoseHeaderSaysSolidIsStillBinary) {
  auto s = tmm::to_binary_stl(cube(), "solid but binary");
  tmm::StlFormat f{};
  EXPECT_EQ(tmm::parse_stl(s, "x.stl", &f).size(), 12u);
  EXPECT_EQ(f, tmm::StlFormat::binary);
}

TEST(Stl, GeneratedSolidsAreValid) {
  EXPECT_NO_THROW(tmm::validate_solid(tmm::uv_sphere({0, 0, 0}, 5, 12, 24), "sphere"));
  EXPECT_NO_THROW(tmm::validate_solid(
      tmm::heightfield_solid(0, 10, 0, 10, 7, 5, 0, [](double x, double y) { return 2 + 0.1 * x + 0.05 * y * y; }),
      "relief"));
  EXPECT_NO_THROW(tmm::validate_solid(tmm::extrude_xz({{0, 0}, {4, 0}, {4, 3}, {2, 1}, {0, 3}}, 0, 2), "notch"));
}

TEST(Stl, TruncatedBinary) {
  auto s = tmm::to_binary_stl(cube());
  s.resize(s.size() - 7);
  const auto e = error_of(s);
  EXPECT_NE(e.find("part.stl"), std::string::npos) << e;
  EXPECT_NE(e.find("truncated"), std::string::npos) << e;
  EXPECT_NE(e.find("12 triangles"), std::string::npos) << e;
  EXPECT_NE(error_of(std::string(40, 'x')).find("truncated"), std::string::npos);
  EXPECT_NE(error_of("").find("truncated"), std::string::npos);
}

TEST(Stl, TruncatedAndMalformedAscii) {
  auto s = tmm::to_ascii_stl(cube());
  const std::string cut_mid = error_of(s.substr(0, s.size() / 2));
  EXPECT_EQ(cut_mid.rfind("part.stl: ", 0), 0u) << cut_mid;
  // Cut after a whole facet: the file ends before "endsolid".
  const std::string whole = s.substr(0, s.find("endfacet") + 9);
  EXPECT_NE(error_of(whole).find("truncated ASCII STL"), std::string::npos) << error_of(whole);
  const std::size_t v = s.find("vertex");
  const std::string bad = s.substr(0, v) + "vortex" + s.substr(v + 6);
  EXPECT_NE(error_of(bad).find("expected 'vertex'"), std::string::npos) << error_of(bad);
  const std::string word = s.substr(0, v + 7) + "q" + s.substr(v + 8);
  EXPECT_NE(error_of(word).find("is not a number"), std::string::npos) << error_of(word);
  EXPECT_NE(error_of("solid x\nendsolid x\n").find("no triangles"), std::string::npos);
}

TEST(Stl, NonFiniteCoordinates) {
  const std::string s = tmm::to_ascii_stl(cube());
  const std::size_t at = s.find("vertex", s.find("facet", s.find("facet") + 1)) + 7;  // second triangle
  const std::size_t end = s.find(' ', at);
  const std::string bad = s.substr(0, at) + "nan" + s.substr(end);
  const auto e = error_of(bad);
  EXPECT_NE(e.find("triangle 1"), std::string::npos) << e;
  EXPECT_NE(e.find("non-finite"), std::string::npos) << e;
  auto b = tmm::to_binary_stl(cube());
  const float inf = INFINITY;
  std::memcpy(b.data() + 84 + 50 * 3 + 12 + 4, &inf, 4);
  EXPECT_NE(error_of(b).find("triangle 3 has a non-finite"), std::string::npos) << error_of(b);
}

TEST(Stl, OpenMesh) {
  auto m = cube();
  m.triangles.pop_back();
  const auto e = error_of(tmm::to_binary_stl(m));
  EXPECT_NE(e.find("open mesh"), std::string::npos) << e;
  EXPECT_NE(e.find("edge"), std::string::npos) << e;
}

TEST(Stl, NonManifoldEdge) {
  auto m = cube();
  // A fin sharing edge 0-1 with the cube: three triangles on that edge.
  m.vertices.emplace_back(5, -5, -5);
  m.triangles.push_back({0, 1, 8});
  m.triangles.push_back({1, 0, 8});
  const auto e = error_of(tmm::to_binary_stl(m));
  EXPECT_NE(e.find("non-manifold"), std::string::npos) << e;
  EXPECT_NE(e.find("shared by 4 triangles"), std::string::npos) << e;
}

TEST(Stl, FlippedTriangleAndInvertedMesh) {
  auto m = cube();
  std::swap(m.triangles[5][1], m.triangles[5][2]);
  const auto e = error_of(tmm::to_binary_stl(m));
  EXPECT_NE(e.find("inconsistent winding"), std::string::npos) << e;
  EXPECT_NE(e.find("5"), std::string::npos) << e;
  auto inv = cube();
  for (auto& t : inv.triangles) std::swap(t[1], t[2]);
  const auto e2 = error_of(tmm::to_binary_stl(inv));
  EXPECT_NE(e2.find("inverted"), std::string::npos) << e2;
}

TEST(Stl, DegenerateTriangles) {
  // A needle: collinear corners.
  tmm::TriangleMesh m = cube();
  m.vertices.push_back(0.5 * (m.vertices[0] + m.vertices[1]));
  m.triangles.push_back({0, 1, 8});
  EXPECT_NE(error_of(tmm::to_binary_stl(m), true).find("degenerate"), std::string::npos);
  // Repeated corner.
  tmm::TriangleMesh r = cube();
  r.triangles[0][1] = r.triangles[0][0];
  EXPECT_NE(error_of(tmm::to_binary_stl(r)).find("triangle 0 is degenerate"), std::string::npos);
}

TEST(Stl, MissingFile) {
  try {
    (void)tmm::load_solid_stl("no/such/part.stl");
    FAIL();
  } catch (const tmm::MeshError& e) {
    EXPECT_NE(std::string(e.what()).find("no/such/part.stl: cannot open"), std::string::npos);
  }
}
