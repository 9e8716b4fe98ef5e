// Scene files and bare STL parts: placement, the shipped sample scene, and
// bad input (unknown keys, bad tools, a tool larger than the workspace, an
// empty scene, a bad STL referenced by a scene).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "telemill/core/profile.hpp"
#include "telemill/mesh/scene_file.hpp"

namespace fs = std::filesystem;
namespace tmm = telemill::mesh;
using telemill::MachinePoint;

namespace {

class SceneFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("telemill-mesh-scene-" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    tmm::write_binary_stl(tmm::box_mesh({0, 0, 0}, {10, 8, 4}), dir_ / "block.stl");
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return dir_ / name;
  }
  std::string error_of(const std::string& text) {
    try {
      (void)tmm::load_mesh_scene(write("s.toml", text), profile_);
    } catch (const std::exception& e) {
      return e.what();
    }
    return "";
  }
  fs::path dir_;
  telemill::MachineProfile profile_ = telemill::machine_profile_by_name("hobby-router");
};

}  // namespace

TEST_F(SceneFiles, BareStlIsCentredOnTheTable) {
  const auto scene = tmm::load_mesh_scene(dir_ / "block.stl", profile_);
  ASSERT_EQ(scene.bodies.size(), 1u);
  const auto lo = scene.bodies[0].min_corner(), hi = scene.bodies[0].max_corner();
  const auto env_lo = profile_.envelope_min_M(), env_hi = profile_.envelope_max_M();
  EXPECT_NEAR(0.5 * (lo.x() + hi.x()), 0.5 * (env_lo.x() + env_hi.x()), 1e-9);
  EXPECT_NEAR(0.5 * (lo.y() + hi.y()), 0.5 * (env_lo.y() + env_hi.y()), 1e-9);
  EXPECT_NEAR(lo.z(), scene.plane_z_mm, 1e-9);
  EXPECT_EQ(scene.tool.kind, telemill::ToolShape{}.kind);
  const auto st = telemill::load_scene(dir_ / "block.stl", profile_);
  const MachinePoint top(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()), hi.z() + 0.01);
  EXPECT_FALSE(st->collides(top));
  EXPECT_TRUE(st->collides(MachinePoint(top.x(), top.y(), hi.z() - 0.01)));
}

TEST_F(SceneFiles, ComposesPartsFixturesAndTool) {
  const auto scene = tmm::load_mesh_scene(write("s.toml", R"(
[scene]
name = "two"
[tool]
kind = "flat"
radius_mm = 2.0
length_mm = 40
[tooling]
plane_z_mm = 3.0
[[part]]
file = "block.stl"
rotate_deg = [0, 0, 90]
translate_mm = [5, 0, 0]
[[fixture]]
kind = "box"
min_mm = [-20, -2, 0]
max_mm = [-15, 2, 6]
)"),
                                          profile_);
  EXPECT_EQ(scene.name, "two");
  EXPECT_EQ(scene.tool.kind, telemill::ToolKind::flat);
  ASSERT_EQ(scene.bodies.size(), 2u);
  EXPECT_NEAR(scene.plane_z_mm, profile_.envelope_min_M().z() + 3.0, 1e-12);
  // Rotated 90 degrees: 8 mm along x, 10 along y, centred 5 mm right of the table point.
  const auto lo = scene.bodies[0].min_corner(), hi = scene.bodies[0].max_corner();
  EXPECT_NEAR(hi.x() - lo.x(), 8.0, 1e-9);
  EXPECT_NEAR(hi.y() - lo.y(), 10.0, 1e-9);
  EXPECT_NEAR(0.5 * (lo.x() + hi.x()), 0.5 * (profile_.envelope_min_M().x() + profile_.envelope_max_M().x()) + 5.0,
              1e-9);
  EXPECT_NE(scene.stencil->describe().find("flat end mill"), std::string::npos);
}

TEST_F(SceneFiles, ShippedSampleSceneLoads) {
  const fs::path file = fs::path(TELEMILL_CONFIG_DIR) / "scenes" / "die-block.toml";
  const auto scene = tmm::load_mesh_scene(file, profile_);
  EXPECT_EQ(scene.name, "die-block");
  EXPECT_EQ(scene.bodies.size(), 3u);
  EXPECT_GT(scene.bodies[0].size(), 10000u);
  // The tool parked above the envelope centre is free; in the block it is not.
  const Eigen::Vector3d c = 0.5 * (profile_.envelope_min_M().v + profile_.envelope_max_M().v);
  EXPECT_FALSE(scene.stencil->collides(MachinePoint(c.x(), c.y(), profile_.envelope_max_M().z() - 1.0)));
  EXPECT_TRUE(scene.stencil->collides(MachinePoint(c.x() - 15.0, c.y(), scene.plane_z_mm + 5.0)));
}

TEST_F(SceneFiles, EmptyScene) {
  const auto e = error_of("[scene]\nname = \"nothing\"\n");
  EXPECT_NE(e.find("s.toml"), std::string::npos) << e;
  EXPECT_NE(e.find("empty"), std::string::npos) << e;
}

TEST_F(SceneFiles, ToolLargerThanTheWorkspace) {
  const auto e = error_of("[tool]\nradius_mm = 60\nlength_mm = 80\n[[part]]\nfile = \"block.stl\"\n");
  EXPECT_NE(e.find("tool.radius_mm"), std::string::npos) << e;
  EXPECT_NE(e.find("larger than the workspace"), std::string::npos) << e;
}

TEST_F(SceneFiles, BadKeysAndValues) {
  EXPECT_NE(error_of("[[part]]\nfile = \"block.stl\"\ncolour = 3\n").find("part[1].colour: unknown key"),
            std::string::npos);
  EXPECT_NE(error_of("[tool]\nkind = \"drill\"\n[[part]]\nfile = \"block.stl\"\n").find("tool.kind"),
            std::string::npos);
  EXPECT_NE(error_of("[tool]\nradius_mm = -1\n[[part]]\nfile = \"block.stl\"\n").find("radius_mm must be positive"),
            std::string::npos);
  EXPECT_NE(error_of("[tool]\nkind = \"bull-nose\"\ncorner_radius_mm = 3\n[[part]]\nfile = \"block.stl\"\n")
                .find("corner_radius_mm"),
            std::string::npos);
  EXPECT_NE(error_of("[[part]]\nfile = \"block.stl\"\nscale = -1\n").find("part[1].scale"), std::string::npos);
  EXPECT_NE(error_of("[[part]]\nfile = \"block.stl\"\ntranslate_mm = [1, 2]\n").find("translate_mm"),
            std::string::npos);
  EXPECT_NE(error_of("[[fixture]]\nkind = \"box\"\nmin_mm = [0,0,0]\nmax_mm = [1,-1,1]\n").find("fixture[1].max_mm"),
            std::string::npos);
  EXPECT_NE(error_of("[[part]\nfile = 1").find("syntax"), std::string::npos);
  EXPECT_NE(error_of("[[part]]\nfile = \"block.stl\"\ntranslate_mm = [0, 0, 100]\n").find("above the envelope top"),
            std::string::npos);
}

TEST_F(SceneFiles, BadStlInAScene) {
  std::ofstream(dir_ / "broken.stl", std::ios::binary) << "solid x\nfacet normal 0 0 1\n";
  const auto e = error_of("[[part]]\nfile = \"broken.stl\"\n");
  EXPECT_NE(e.find("broken.stl"), std::string::npos) << e;
  EXPECT_NE(e.find("truncated"), std::string::npos) << e;
  const auto m = error_of("[[part]]\nfile = \"missing.stl\"\n");
  EXPECT_NE(m.find("missing.stl: cannot open"), std::string::npos) << m;
  try {
    (void)telemill::load_scene(dir_ / "nope.toml", profile_);
    FAIL();
  } catch (const std::runtime_error& ex) {
    EXPECT_NE(std::string(ex.what()).find("nope.toml: cannot open"), std::string::npos);
  }
}
