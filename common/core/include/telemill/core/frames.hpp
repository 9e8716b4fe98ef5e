#pragma once
// Frame-tagged points and vectors.
//
// Haptic space (H) is where the operator's grip moves; machine space (M) is
// where the cutter moves. They differ by a scale and a clutch offset
// (see mapping.hpp), so a point from one must never be used as a point of the
// other. Each is its own type: mixing them does not compile. All lengths are
// millimetres.
//
// Naming follows the monogram habit: p_M is a position in machine space,
// d_H a displacement in haptic space, f_H a force in haptic space (newtons).

#include <Eigen/Core>

namespace telemill {

struct HapticFrame {
  static constexpr const char* name = "haptic";
};
struct MachineFrame {
  static constexpr const char* name = "machine";
};

// A displacement (or velocity, or any free vector) expressed in Frame.
template <typename Frame>
struct Vec3 {
  Eigen::Vector3d v{Eigen::Vector3d::Zero()};

  constexpr Vec3() = default;
  explicit Vec3(const Eigen::Vector3d& e) : v(e) {}
  Vec3(double x, double y, double z) : v(x, y, z) {}

  double x() const { return v.x(); }
  double y() const { return v.y(); }
  double z() const { return v.z(); }
  double operator[](int i) const { return v[i]; }
  double norm() const { return v.norm(); }
  bool all_finite() const { return v.allFinite(); }

  friend Vec3 operator+(const Vec3& a, const Vec3& b) { return Vec3(Eigen::Vector3d(a.v + b.v)); }
  friend Vec3 operator-(const Vec3& a, const Vec3& b) { return Vec3(Eigen::Vector3d(a.v - b.v)); }
  friend Vec3 operator-(const Vec3& a) { return Vec3(Eigen::Vector3d(-a.v)); }
  friend Vec3 operator*(const Vec3& a, double s) { return Vec3(Eigen::Vector3d(a.v * s)); }
  friend Vec3 operator*(double s, const Vec3& a) { return Vec3(Eigen::Vector3d(a.v * s)); }
  friend Vec3 operator/(const Vec3& a, double s) { return Vec3(Eigen::Vector3d(a.v / s)); }
  Vec3& operator+=(const Vec3& b) {
    v += b.v;
    return *this;
  }
  Vec3& operator-=(const Vec3& b) {
    v -= b.v;
    return *this;
  }
  friend bool operator==(const Vec3& a, const Vec3& b) { return a.v == b.v; }
};

// A position (a point, in millimetres) in Frame. Points subtract to vectors and
// translate by vectors; they do not add to each other.
template <typename Frame>
struct Point3 {
  Eigen::Vector3d v{Eigen::Vector3d::Zero()};

  constexpr Point3() = default;
  explicit Point3(const Eigen::Vector3d& e) : v(e) {}
  Point3(double x, double y, double z) : v(x, y, z) {}

  double x() const { return v.x(); }
  double y() const { return v.y(); }
  double z() const { return v.z(); }
  double operator[](int i) const { return v[i]; }
  bool all_finite() const { return v.allFinite(); }

  friend Vec3<Frame> operator-(const Point3& a, const Point3& b) { return Vec3<Frame>(Eigen::Vector3d(a.v - b.v)); }
  friend Point3 operator+(const Point3& a, const Vec3<Frame>& d) { return Point3(Eigen::Vector3d(a.v + d.v)); }
  friend Point3 operator-(const Point3& a, const Vec3<Frame>& d) { return Point3(Eigen::Vector3d(a.v - d.v)); }
  Point3& operator+=(const Vec3<Frame>& d) {
    v += d.v;
    return *this;
  }
  friend bool operator==(const Point3& a, const Point3& b) { return a.v == b.v; }
};

using HapticPoint = Point3<HapticFrame>;
using MachinePoint = Point3<MachineFrame>;
using HapticVec = Vec3<HapticFrame>;
using MachineVec = Vec3<MachineFrame>;
// Force on the grip, newtons, in haptic space.
using HapticForce = Vec3<HapticFrame>;

inline double distance(const MachinePoint& a, const MachinePoint& b) {
  return (a - b).norm();
}
inline double distance(const HapticPoint& a, const HapticPoint& b) {
  return (a - b).norm();
}

}  // namespace telemill
