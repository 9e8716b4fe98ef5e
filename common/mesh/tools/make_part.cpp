// Writes the sample part: a die block (40 x 30 x 12 mm) with a rounded
// rectangular pocket, a domed boss standing in the pocket and a chamfered
// rim, as a binary STL, and a shaded oblique picture of it as SVG.
//
//   telemill-make-part OUT.stl [OUT.svg]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include "telemill/mesh/shapes.hpp"
#include "telemill/mesh/triangle_mesh.hpp"

namespace tmm = telemill::mesh;

namespace {

constexpr double kHalfX = 20.0, kHalfY = 15.0, kTop = 12.0;

double smoothstep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

// Signed distance to a rounded rectangle (negative inside).
double rounded_rect(double x, double y, double hx, double hy, double r) {
  const double qx = std::abs(x) - hx + r, qy = std::abs(y) - hy + r;
  return std::hypot(std::max(qx, 0.0), std::max(qy, 0.0)) + std::min(std::max(qx, qy), 0.0) - r;
}

double height(double x, double y) {
  double z = kTop;
  // Chamfer round the rim.
  const double edge = -rounded_rect(x, y, kHalfX, kHalfY, 0.0);
  z -= std::max(0.0, 1.5 - edge);
  // Pocket 6 mm deep with 2 mm wide sloped walls.
  const double pocket = rounded_rect(x - 3.0, y, 11.0, 9.0, 3.0);
  z -= 6.0 * (1.0 - smoothstep(-1.0, 1.0, pocket));
  // Domed boss in the pocket.
  const double rb = std::hypot(x - 5.0, y - 1.0);
  if (rb < 4.0) z = std::max(z, kTop - 6.0 + 4.0 * std::sqrt(1.0 - (rb / 4.0) * (rb / 4.0)));
  return z;
}

tmm::TriangleMesh part(int nx, int ny) {
  return tmm::heightfield_solid(-kHalfX, kHalfX, -kHalfY, kHalfY, nx, ny, 0.0, height);
}

// Painter's algorithm on an oblique view, Lambert shading.
std::string svg(const tmm::TriangleMesh& m) {
  const Eigen::Vector3d light = Eigen::Vector3d(-0.4, -0.6, 0.7).normalized();
  const double az = -0.6, el = 0.55;
  auto view = [&](const Eigen::Vector3d& p) {
    const double x = std::cos(az) * p.x() - std::sin(az) * p.y();
    const double y = std::sin(az) * p.x() + std::cos(az) * p.y();
    return Eigen::Vector3d(x, y * std::sin(el) + p.z() * std::cos(el), y * std::cos(el) - p.z() * std::sin(el));
  };
  struct Face {
    double depth;
    Eigen::Vector3d a, b, c;
    int shade;
  };
  std::vector<Face> faces;
  for (const auto& t : m.triangles) {
    const Eigen::Vector3d& a = m.vertices[t[0]];
    const Eigen::Vector3d& b = m.vertices[t[1]];
    const Eigen::Vector3d& c = m.vertices[t[2]];
    const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
    const Eigen::Vector3d va = view(a), vb = view(b), vc = view(c);
    if ((vb - va).x() * (vc - va).y() - (vb - va).y() * (vc - va).x() <= 0.0) continue;  // back face
    const int shade = static_cast<int>(60 + 180 * std::max(0.0, n.dot(light)));
    faces.push_back({(va.z() + vb.z() + vc.z()) / 3.0, va, vb, vc, shade});
  }
  std::sort(faces.begin(), faces.end(), [](const Face& p, const Face& q) { return p.depth > q.depth; });
  std::ostringstream o;
  o.precision(4);
  const double s = 14.0, ox = 400.0, oy = 330.0;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"800\" height=\"560\" viewBox=\"0 0 800 560\">\n"
    << "<rect width=\"800\" height=\"560\" fill=\"#f4f4f0\"/>\n"
    << "<text x=\"20\" y=\"30\" font-family=\"sans-serif\" font-size=\"16\">die-block.stl: 40 x 30 x 12 mm, "
    << m.size() << "-triangle preview (shipped part is finer)</text>\n";
  for (const auto& f : faces) {
    o << "<polygon points=\"" << ox + s * f.a.x() << ',' << oy - s * f.a.y() << ' ' << ox + s * f.b.x() << ','
      << oy - s * f.b.y() << ' ' << ox + s * f.c.x() << ',' << oy - s * f.c.y() << "\" fill=\"rgb(" << f.shade << ','
      << f.shade << ',' << std::min(255, f.shade + 20) << ")\" stroke=\"none\"/>\n";
  }
  o << "</svg>\n";
  return o.str();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || argc > 3) {
    std::cerr << "usage: telemill-make-part OUT.stl [OUT.svg]\n";
    return 2;
  }
  try {
    const auto m = part(64, 48);
    tmm::validate_solid(m, "die block");
    tmm::write_binary_stl(m, argv[1]);
    std::cout << argv[1] << ": " << m.size() << " triangles\n";
    if (argc == 3) {
      const auto preview = part(40, 30);
      std::ofstream(argv[2]) << svg(preview);
      std::cout << argv[2] << ": " << preview.size() << " triangles drawn\n";
    }
  } catch (const std::exception& e) {
    std::cerr << "telemill-make-part: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
