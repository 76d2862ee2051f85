// The low-level cascade: mixer against its allocation matrix, the geometric attitude error,
// and the closed-loop velocity step response of the rigid body on each axis (documented bounds
// in docs/dynamics.md), plus saturation under commands far beyond the vehicle's ability.
#include "fmpc/dyn/low_level_controller.hpp"
#include "fmpc/dyn/rigid_body_swarm.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>

namespace fmpc::dyn {
namespace {

TEST(DynMixer, UnsaturatedMixReproducesThrustAndTorque) {
  const VehicleParams v;
  LowLevelController c(v, LowLevelGains{}, 0.002);
  const std::uint64_t seed = 7;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const double t = 4.0 * v.hover_thrust() * (1.0 + 0.2 * u(rng));
    const Eigen::Vector3d m(0.02 * u(rng), 0.02 * u(rng), 0.002 * u(rng));
    bool sat = true;
    const Eigen::Vector4d f = c.mix(t, m, &sat);
    ASSERT_FALSE(sat) << "seed " << seed << " trial " << trial;
    const Eigen::Vector4d back = c.allocation() * f;
    EXPECT_NEAR(back[0], t, 1e-12);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(back[k + 1], m[k], 1e-12) << "seed " << seed << " trial " << trial;
  }
}

TEST(DynMixer, SaturatedMixStaysInLimitsAndKeepsRollPitchBeforeYaw) {
  const VehicleParams v;
  LowLevelController c(v, LowLevelGains{}, 0.002);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 500; ++trial) {
    const double t = 12.0 * std::abs(u(rng));
    const Eigen::Vector3d m(0.5 * u(rng), 0.5 * u(rng), 0.1 * u(rng));
    bool sat = false;
    const Eigen::Vector4d f = c.mix(t, m, &sat);
    EXPECT_TRUE((f.array() >= v.rotor_thrust_min - 1e-12).all() && (f.array() <= v.rotor_thrust_max + 1e-12).all());
    const Eigen::Vector4d back = c.allocation() * f;
    // Roll/pitch kept in direction (scaled by the same factor on both axes).
    const Eigen::Vector2d want(m.x(), m.y()), got(back[1], back[2]);
    if (got.norm() > 1e-9) {
      EXPECT_GT(want.normalized().dot(got.normalized()), 1.0 - 1e-9) << "trial " << trial;
    }
  }
  // Hover thrust with a large yaw demand: roll/pitch exact, yaw reduced, thrust exact.
  bool sat = false;
  const Eigen::Vector4d f = c.mix(4.0 * v.hover_thrust(), Eigen::Vector3d(0.01, 0.0, 1.0), &sat);
  const Eigen::Vector4d back = c.allocation() * f;
  EXPECT_TRUE(sat);
  EXPECT_NEAR(back[0], 4.0 * v.hover_thrust(), 1e-12);
  EXPECT_NEAR(back[1], 0.01, 1e-12);
  EXPECT_GT(back[3], 0.0);
  EXPECT_LT(back[3], 1.0);
}

TEST(DynAttitude, ErrorIsZeroAtTheTargetAndTheRotationVectorForSmallAngles) {
  const Eigen::Matrix3d rd = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  EXPECT_LT(attitude_error(rd, rd).norm(), 1e-15);
  const Eigen::Vector3d small(1e-4, -2e-4, 3e-4);
  const Eigen::Matrix3d r = rd * Eigen::AngleAxisd(small.norm(), small.normalized()).toRotationMatrix();
  EXPECT_LT((attitude_error(r, rd) - small).norm(), 1e-10);  // e_R ~ log(R_d^T R) to first order
  const Eigen::Vector3d dir = Eigen::Vector3d(0.3, -0.2, 1.0).normalized();
  const Eigen::Matrix3d d = desired_rotation(dir, 0.7);
  EXPECT_LT((d.transpose() * d - Eigen::Matrix3d::Identity()).norm(), 1e-14);
  EXPECT_NEAR(d.determinant(), 1.0, 1e-14);
  EXPECT_LT((d.col(2) - dir).norm(), 1e-14);
  EXPECT_NEAR(std::atan2(d(1, 0), d(0, 0)), 0.7, 0.05);  // heading approximately kept
}

struct StepMetrics {
  double rise_time = NAN;   //!< 10 % to 90 % [s]
  double overshoot = 0.0;   //!< fraction of the step
  double steady_error = 0.0;  //!< |v - v_sp| averaged over the last second [m/s]
  double cross = 0.0;       //!< largest velocity on the other axes [m/s]
};

StepMetrics step_response(int axis, double step, SwarmSettings s, double duration = 5.0) {
  RigidBodySwarm swarm(1, s);
  swarm.reset(Eigen::Matrix3Xd::Constant(3, 1, 0.0) + Eigen::Vector3d(0, 0, 2).replicate(1, 1));
  Eigen::Matrix3Xd u = Eigen::Matrix3Xd::Zero(3, 1);
  u(axis, 0) = step;
  StepMetrics r;
  double t10 = NAN, t90 = NAN, peak = 0.0, tail = 0.0;
  int tail_n = 0;
  const double dt = s.control_dt;
  const int n = static_cast<int>(std::round(duration / dt));
  for (int k = 1; k <= n; ++k) {
    swarm.advance(u, dt);
    const double t = k * dt, v = swarm.velocities()(axis, 0) / step;
    if (std::isnan(t10) && v >= 0.1) t10 = t;
    if (std::isnan(t90) && v >= 0.9) t90 = t;
    peak = std::max(peak, v);
    for (int o = 0; o < 3; ++o)
      if (o != axis) r.cross = std::max(r.cross, std::abs(swarm.velocities()(o, 0)));
    if (t > duration - 1.0) tail += std::abs(swarm.velocities()(axis, 0) - step), ++tail_n;
  }
  r.rise_time = t90 - t10;
  r.overshoot = std::max(0.0, peak - 1.0);
  r.steady_error = tail / tail_n;
  return r;
}

// Bounds documented in docs/dynamics.md ("Velocity step response").
TEST(DynStepResponse, EachAxisMeetsRiseOvershootAndSteadyStateBounds) {
  const char* names[] = {"x", "y", "z"};
  for (int axis = 0; axis < 3; ++axis) {
    const StepMetrics m = step_response(axis, 1.0, SwarmSettings{});
    std::printf("axis %s: rise %.3f s, overshoot %.1f %%, steady error %.4f m/s, cross %.4f m/s\n", names[axis],
                m.rise_time, 100.0 * m.overshoot, m.steady_error, m.cross);
    EXPECT_LT(m.rise_time, 0.45) << names[axis];
    EXPECT_GT(m.rise_time, 0.2) << names[axis];  // not faster than the attitude loop allows
    EXPECT_LT(m.overshoot, 0.10) << names[axis];
    EXPECT_LT(m.steady_error, 0.01) << names[axis];
    EXPECT_LT(m.cross, 0.05) << names[axis];
  }
}

TEST(DynSaturation, RotorThrustsTiltAndCollectiveStayWithinLimits) {
  SwarmSettings s;
  RigidBodySwarm swarm(1, s);
  swarm.reset(Eigen::Vector3d(0, 0, 10).replicate(1, 1));
  const double lo = s.vehicle.rotor_thrust_min, hi = s.vehicle.rotor_thrust_max;
  const Eigen::Vector3d commands[] = {{30, -30, 30}, {-30, 30, -30}, {0, 0, 50}, {40, 0, -40}};
  double max_tilt = 0.0;
  bool saw_max = false;
  for (const Eigen::Vector3d& c : commands) {
    for (int k = 0; k < 1000; ++k) {  // 2 s each, checked at every low-level period
      const StepResult res = swarm.advance(c.replicate(1, 1), s.control_dt);
      ASSERT_EQ(res.status, StepStatus::kOk);
      const Eigen::Vector4d f = swarm.rotor_thrusts().col(0);
      ASSERT_TRUE((f.array() >= lo - 1e-12).all() && (f.array() <= hi + 1e-12).all()) << f.transpose();
      saw_max = saw_max || f.maxCoeff() > hi - 1e-3;
      const Eigen::Quaterniond q(swarm.attitudes()(0, 0), swarm.attitudes()(1, 0), swarm.attitudes()(2, 0),
                                 swarm.attitudes()(3, 0));
      max_tilt = std::max(max_tilt, std::acos(std::clamp(q.toRotationMatrix()(2, 2), -1.0, 1.0)));
      ASSERT_LT(swarm.velocities().col(0).cwiseAbs().maxCoeff(), s.gains.max_velocity_setpoint + 0.5);
    }
  }
  std::printf("max tilt %.1f deg (limit %.1f deg)\n", max_tilt * 180 / M_PI, s.gains.max_tilt * 180 / M_PI);
  EXPECT_TRUE(saw_max) << "the test never reached the rotor limit";
  EXPECT_LT(max_tilt, s.gains.max_tilt + 10.0 * M_PI / 180.0);  // desired tilt capped; attitude overshoot
}

}  // namespace
}  // namespace fmpc::dyn
