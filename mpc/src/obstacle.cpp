#include <fmpc/mpc/obstacle.hpp>

#include <Eigen/Geometry>
#include <algorithm>

namespace fmpc {

Obstacle Obstacle::sphere(const Eigen::Vector3d& c, double r) {
  Obstacle o;
  o.type = Type::kSphere;
  o.center = c;
  o.radius = r;
  return o;
}

Obstacle Obstacle::cylinder(const Eigen::Vector2d& c, double r) {
  Obstacle o;
  o.type = Type::kCylinder;
  o.center = Eigen::Vector3d(c.x(), c.y(), 0.0);
  o.radius = r;
  return o;
}

Obstacle Obstacle::box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  Obstacle o;
  o.type = Type::kBox;
  o.min = lo;
  o.max = hi;
  return o;
}

Eigen::Vector3d nearest_point(const Obstacle& o, const Eigen::Vector3d& p, bool planar) {
  switch (o.type) {
    case Obstacle::Type::kSphere: {
      Eigen::Vector3d c = o.center;
      if (planar) c.z() = p.z();  // x-y mode: the sphere is seen as a column through its centre
      const Eigen::Vector3d d = p - c;
      const double n = d.norm();
      if (n <= o.radius) return p;  // inside
      return c + d * (o.radius / n);
    }
    case Obstacle::Type::kCylinder: {
      const Eigen::Vector3d c(o.center.x(), o.center.y(), p.z());
      const Eigen::Vector3d d = p - c;
      const double n = d.head<2>().norm();
      if (n <= o.radius) return p;
      return c + d * (o.radius / n);
    }
    case Obstacle::Type::kBox: {
      Eigen::Vector3d q = p.cwiseMax(o.min).cwiseMin(o.max);
      if (planar) q.z() = p.z();
      return q;
    }
  }
  return p;
}

double clearance(const Obstacle& o, const Eigen::Vector3d& p, bool planar) {
  Eigen::Vector3d d = p - nearest_point(o, p, planar);
  if (planar) d.z() = 0.0;
  return d.norm();
}

}  // namespace fmpc
