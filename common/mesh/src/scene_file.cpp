#include "telemill/mesh/scene_file.hpp"

#include <toml++/toml.h>

#include <Eigen/Geometry>
#include <cctype>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

namespace telemill::mesh {
namespace {

[[noreturn]] void fail(const std::string& src, const std::string& key, const std::string& what) {
  throw SceneError(src + ": " + key + ": " + what);
}

void check_keys(const toml::table& t, const std::set<std::string>& allowed, const std::string& src,
                const std::string& where) {
  for (const auto& [k, v] : t) {
    (void)v;
    if (!allowed.count(std::string(k.str()))) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      fail(src, where + "." + std::string(k.str()), "unknown key (known: " + list + ")");
    }
  }
}

double get_number(const toml::table& t, const std::string& key, double fallback, const std::string& src,
                  const std::string& where) {
  const auto* node = t.get(key);
  if (!node) return fallback;
  std::optional<double> v;
  if (node->is_floating_point()) v = node->as_floating_point()->get();
  if (node->is_integer()) v = static_cast<double>(node->as_integer()->get());
  if (!v) fail(src, where + "." + key, "must be a number");
  if (!std::isfinite(*v)) fail(src, where + "." + key, "must be finite");
  return *v;
}

Eigen::Vector3d get_vec3(const toml::table& t, const std::string& key, const Eigen::Vector3d& fallback,
                         const std::string& src, const std::string& where) {
  const auto* node = t.get(key);
  if (!node) return fallback;
  const auto* arr = node->as_array();
  if (!arr || arr->size() != 3) fail(src, where + "." + key, "must be an array of 3 numbers");
  Eigen::Vector3d v;
  for (std::size_t i = 0; i < 3; ++i) {
    const auto& e = (*arr)[i];
    if (e.is_floating_point()) {
      v[static_cast<Eigen::Index>(i)] = e.as_floating_point()->get();
    } else if (e.is_integer()) {
      v[static_cast<Eigen::Index>(i)] = static_cast<double>(e.as_integer()->get());
    } else {
      fail(src, where + "." + key, "must be an array of 3 numbers");
    }
    if (!std::isfinite(v[static_cast<Eigen::Index>(i)])) fail(src, where + "." + key, "must be finite");
  }
  return v;
}

std::string get_string(const toml::table& t, const std::string& key, const std::string& fallback,
                       const std::string& src, const std::string& where) {
  const auto* node = t.get(key);
  if (!node) return fallback;
  if (!node->is_string()) fail(src, where + "." + key, "must be a string");
  return node->as_string()->get();
}

const toml::table* get_table(const toml::table& root, const std::string& key, const std::string& src) {
  const auto* node = root.get(key);
  if (!node) return nullptr;
  if (!node->is_table()) fail(src, key, "must be a table ([" + key + "])");
  return node->as_table();
}

BodySpec parse_body(const toml::table& t, const std::string& src, const std::string& where,
                    const std::filesystem::path& base, bool fixture) {
  BodySpec b;
  b.label = where;
  std::string kind = "stl";
  if (fixture) {
    kind = get_string(t, "kind", "", src, where);
    if (kind != "box" && kind != "stl") fail(src, where + ".kind", "must be \"box\" or \"stl\", got \"" + kind + "\"");
  }
  if (kind == "box") {
    check_keys(t, {"kind", "min_mm", "max_mm"}, src, where);
    if (!t.get("min_mm") || !t.get("max_mm")) fail(src, where, "a box fixture needs min_mm and max_mm");
    b.is_box = true;
    b.box_min_mm = get_vec3(t, "min_mm", Eigen::Vector3d::Zero(), src, where);
    b.box_max_mm = get_vec3(t, "max_mm", Eigen::Vector3d::Zero(), src, where);
    if (!((b.box_max_mm - b.box_min_mm).array() > 0.0).all()) {
      fail(src, where + ".max_mm", "must exceed min_mm on every axis");
    }
    return b;
  }
  std::set<std::string> keys{"file", "scale", "rotate_deg", "translate_mm", "place"};
  if (fixture) keys.insert("kind");
  check_keys(t, keys, src, where);
  const std::string file = get_string(t, "file", "", src, where);
  if (file.empty()) fail(src, where + ".file", "missing: name the STL file");
  b.file = std::filesystem::path(file).is_absolute() ? std::filesystem::path(file) : base / file;
  b.placement.scale = get_number(t, "scale", 1.0, src, where);
  if (!(b.placement.scale > 0.0))
    fail(src, where + ".scale", "must be positive (a negative scale turns the solid inside out)");
  b.placement.rotate_deg = get_vec3(t, "rotate_deg", Eigen::Vector3d::Zero(), src, where);
  b.placement.translate_mm = get_vec3(t, "translate_mm", Eigen::Vector3d::Zero(), src, where);
  const std::string place = get_string(t, "place", "centred", src, where);
  if (place != "centred" && place != "as-is")
    fail(src, where + ".place", "must be \"centred\" or \"as-is\", got \"" + place + "\"");
  b.placement.centred = place == "centred";
  return b;
}

ToolShape parse_tool(const toml::table* t, const std::string& src) {
  ToolShape tool{};
  if (!t) return tool;
  check_keys(*t, {"kind", "radius_mm", "corner_radius_mm", "length_mm"}, src, "tool");
  const std::string kind = get_string(*t, "kind", "ball", src, "tool");
  if (kind == "ball") {
    tool.kind = ToolKind::ball;
  } else if (kind == "flat") {
    tool.kind = ToolKind::flat;
  } else if (kind == "bull-nose") {
    tool.kind = ToolKind::bull_nose;
  } else {
    fail(src, "tool.kind", "must be \"ball\", \"flat\" or \"bull-nose\", got \"" + kind + "\"");
  }
  tool.radius_mm = get_number(*t, "radius_mm", tool.radius_mm, src, "tool");
  tool.corner_radius_mm = get_number(*t, "corner_radius_mm", tool.kind == ToolKind::bull_nose ? 0.5 : 0.0, src, "tool");
  tool.length_mm = get_number(*t, "length_mm", tool.length_mm, src, "tool");
  try {
    (void)ToolModel::from(tool);
  } catch (const std::invalid_argument& e) {
    fail(src, "tool", e.what());
  }
  return tool;
}

Eigen::Matrix3d rotation(const Eigen::Vector3d& deg) {
  const Eigen::Vector3d r = deg * (M_PI / 180.0);
  return (Eigen::AngleAxisd(r.z(), Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(r.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(r.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

}  // namespace

TriangleMesh box_mesh(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  TriangleMesh m;
  for (int i = 0; i < 8; ++i) {
    m.vertices.emplace_back((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(), (i & 4) ? hi.z() : lo.z());
  }
  // Two triangles per face, counter-clockwise seen from outside.
  m.triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                 {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return m;
}

SceneSpec parse_scene(std::string_view text, const std::string& src, const std::filesystem::path& base) {
  toml::table root;
  try {
    root = toml::parse(text, src);
  } catch (const toml::parse_error& e) {
    std::ostringstream o;
    o << "line " << e.source().begin.line << ": " << e.description();
    fail(src, "syntax", o.str());
  }
  check_keys(root, {"scene", "tool", "tooling", "part", "fixture"}, src, "scene file");
  SceneSpec s;
  if (const auto* sc = get_table(root, "scene", src)) {
    check_keys(*sc, {"name", "description"}, src, "scene");
    s.name = get_string(*sc, "name", "", src, "scene");
    (void)get_string(*sc, "description", "", src, "scene");
  }
  if (s.name.empty()) s.name = std::filesystem::path(src).stem().string();
  s.tool = parse_tool(get_table(root, "tool", src), src);
  if (const auto* tp = get_table(root, "tooling", src)) {
    check_keys(*tp, {"plane_z_mm"}, src, "tooling");
    s.plane_z_mm = get_number(*tp, "plane_z_mm", 0.0, src, "tooling");
  }
  auto bodies = [&](const char* key, bool fixture, std::vector<BodySpec>& out) {
    const auto* node = root.get(key);
    if (!node) return;
    const auto* arr = node->as_array();
    if (!arr) fail(src, key, std::string("must be an array of tables ([[") + key + "]])");
    for (std::size_t i = 0; i < arr->size(); ++i) {
      const std::string where = std::string(key) + "[" + std::to_string(i + 1) + "]";
      const auto* t = (*arr)[i].as_table();
      if (!t) fail(src, where, "must be a table");
      out.push_back(parse_body(*t, src, where, base, fixture));
    }
  };
  bodies("part", false, s.parts);
  bodies("fixture", true, s.fixtures);
  if (s.parts.empty() && s.fixtures.empty()) {
    fail(src, "part", "the scene is empty: it defines no [[part]] and no [[fixture]]");
  }
  return s;
}

MeshScene build_scene(const SceneSpec& spec, const MachineProfile& profile, const std::string& src,
                      MeshStencilOptions options) {
  const MachinePoint lo = profile.envelope_min_M();
  const MachinePoint hi = profile.envelope_max_M();
  const double span_x = hi.x() - lo.x(), span_y = hi.y() - lo.y(), span_z = hi.z() - lo.z();
  if (!(span_x > 0.0 && span_y > 0.0 && span_z > 0.0)) {
    fail(src, "profile", "machine profile '" + profile.name + "' has an empty envelope");
  }
  if (2.0 * spec.tool.radius_mm > std::min(span_x, span_y)) {
    fail(src, "tool.radius_mm",
         "tool of diameter " + std::to_string(2.0 * spec.tool.radius_mm) + " mm is larger than the workspace of '" +
             profile.name + "' (" + std::to_string(span_x) + " x " + std::to_string(span_y) + " mm)");
  }
  if (spec.plane_z_mm < 0.0 || spec.plane_z_mm >= span_z) {
    fail(src, "tooling.plane_z_mm", "must lie within the envelope's height (0 to " + std::to_string(span_z) + " mm)");
  }
  MeshScene scene;
  scene.name = spec.name;
  scene.tool = spec.tool;
  scene.plane_z_mm = lo.z() + spec.plane_z_mm;
  const Eigen::Vector3d table(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()), scene.plane_z_mm);
  auto place = [&](const BodySpec& b) {
    TriangleMesh m;
    if (b.is_box) {
      m = box_mesh(b.box_min_mm + table, b.box_max_mm + table);
    } else {
      m = load_solid_stl(b.file);
      const Eigen::Matrix3d rot = rotation(b.placement.rotate_deg) * b.placement.scale;
      for (auto& v : m.vertices) v = rot * v;
      if (b.placement.centred) {
        const Eigen::Vector3d mn = m.min_corner(), mx = m.max_corner();
        const Eigen::Vector3d shift(-0.5 * (mn.x() + mx.x()), -0.5 * (mn.y() + mx.y()), -mn.z());
        for (auto& v : m.vertices) v += shift;
      }
      for (auto& v : m.vertices) v += b.placement.translate_mm + table;
      // A transform can collapse small triangles (a tiny scale): validate again.
      validate_solid(m, b.file.string() + " (as placed by " + src + " " + b.label + ")");
    }
    if (m.max_corner().z() >= hi.z()) {
      fail(src, b.label,
           "reaches z = " + std::to_string(m.max_corner().z()) + " mm, above the envelope top (" +
               std::to_string(hi.z()) + " mm): there is no free place above it to park the tool");
    }
    scene.bodies.push_back(std::move(m));
    scene.body_labels.push_back(b.label);
  };
  for (const auto& b : spec.parts) place(b);
  for (const auto& b : spec.fixtures) place(b);
  std::size_t n = 0;
  for (const auto& b : scene.bodies) n += b.size();
  std::ostringstream d;
  const char* kind = spec.tool.kind == ToolKind::ball   ? "ball"
                     : spec.tool.kind == ToolKind::flat ? "flat"
                                                        : "bull-nose";
  d << "mesh scene '" << spec.name << "': " << n << " triangles in " << scene.bodies.size() << " bodies, " << kind
    << " end mill r=" << spec.tool.radius_mm << " mm, length " << spec.tool.length_mm
    << " mm, tooling plane z=" << scene.plane_z_mm << " mm";
  scene.stencil = std::make_shared<MeshStencil>(scene.bodies, spec.tool, scene.plane_z_mm, d.str(), options);
  return scene;
}

MeshScene load_mesh_scene(const std::filesystem::path& file, const MachineProfile& profile,
                          MeshStencilOptions options) {
  auto ext = file.extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".stl") {
    SceneSpec s;
    s.name = file.stem().string();
    BodySpec b;
    b.label = "part";
    b.file = file;
    s.parts.push_back(b);
    return build_scene(s, profile, file.string(), options);
  }
  std::ifstream in(file);
  if (!in) throw SceneError(file.string() + ": cannot open scene file");
  std::ostringstream ss;
  ss << in.rdbuf();
  const auto spec = parse_scene(ss.str(), file.string(), file.parent_path());
  return build_scene(spec, profile, file.string(), options);
}

}  // namespace telemill::mesh

namespace telemill {
std::shared_ptr<const Stencil> load_scene(const std::filesystem::path& file, const MachineProfile& profile) {
  return mesh::load_mesh_scene(file, profile).stencil;
}

bool is_scene_file(std::string_view arg) {
  auto ends_with = [&](std::string_view ext) {
    if (arg.size() < ext.size()) return false;
    for (std::size_t i = 0; i < ext.size(); ++i) {
      const char c = arg[arg.size() - ext.size() + i];
      if (static_cast<char>(std::tolower(static_cast<unsigned char>(c))) != ext[i]) return false;
    }
    return true;
  };
  return ends_with(".toml") || ends_with(".stl");
}
}  // namespace telemill
