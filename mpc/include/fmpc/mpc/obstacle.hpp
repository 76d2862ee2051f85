// Static convex obstacles (Assumption 4): avoided through their nearest point to the quadcopter.
#pragma once

#include <Eigen/Core>

namespace fmpc {

struct Obstacle {
  enum class Type { kSphere, kCylinder, kBox };
  Type type = Type::kSphere;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  //!< [m] sphere centre; cylinder axis point (z ignored)
  double radius = 0.0;                                //!< [m] sphere / cylinder radius (0 = point / line)
  Eigen::Vector3d min = Eigen::Vector3d::Zero();      //!< [m] box lower corner
  Eigen::Vector3d max = Eigen::Vector3d::Zero();      //!< [m] box upper corner

  static Obstacle sphere(const Eigen::Vector3d& c, double r);
  static Obstacle cylinder(const Eigen::Vector2d& c, double r);  //!< infinite vertical column
  static Obstacle box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi);
};

//! Nearest point of the obstacle's surface-or-interior to p. With planar = true distances are
//! measured in the x-y plane (the returned point has p's z), as the paper's x-y mode does.
Eigen::Vector3d nearest_point(const Obstacle& o, const Eigen::Vector3d& p, bool planar);

//! Clearance: distance from p to the nearest point (0 inside), in the x-y plane when planar.
double clearance(const Obstacle& o, const Eigen::Vector3d& p, bool planar);

//! Distance between two quadcopters [m] in the collision plane: in the x-y plane when planar
//! (the others are vertical cylinders, Sec. 4), else in 3-D. Every collision check and metric uses it.
inline double plane_distance(const Eigen::Vector3d& a, const Eigen::Vector3d& b, bool planar) {
  return planar ? (a - b).head<2>().norm() : (a - b).norm();
}

}  // namespace fmpc
