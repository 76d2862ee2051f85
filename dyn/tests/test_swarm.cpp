// The swarm: hover at equilibrium thrust, convergence as the physics step shrinks, wind
// rejection, hold mode, the position feed mode's Euler reference (Sec. 4.2), determinism.
#include "fmpc/dyn/rigid_body_swarm.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

namespace fmpc::dyn {
namespace {

Eigen::Matrix3Xd column(double x, double y, double z) { return Eigen::Vector3d(x, y, z).replicate(1, 1); }

TEST(DynHover, ClosedLoopHoverStaysWithinOneCentimetreForTenSeconds) {
  for (FeedMode feed : {FeedMode::kVelocity, FeedMode::kPosition}) {
    SwarmSettings s;
    s.feed = feed;
    // Without noise the equilibrium is exact (drift 0); with motion-capture-like pose noise and
    // a noisy velocity estimate the vehicle moves, and must still stay within 1 cm.
    s.disturbances.position_noise = 0.002;
    s.disturbances.velocity_noise = 0.01;
    s.disturbances.attitude_noise = 0.002;
    s.disturbances.seed = 5;
    RigidBodySwarm swarm(1, s);
    swarm.reset(column(0.3, -0.2, 1.5));
    double worst = 0.0;
    for (int k = 0; k < 100; ++k) {
      ASSERT_EQ(swarm.advance(Eigen::Matrix3Xd::Zero(3, 1), 0.1).status, StepStatus::kOk);
      worst = std::max(worst, (swarm.positions().col(0) - Eigen::Vector3d(0.3, -0.2, 1.5)).norm());
      EXPECT_NEAR(swarm.rotor_thrusts().col(0).mean(), s.vehicle.hover_thrust(), 0.05);
    }
    std::printf("hover drift with noise (seed 5), feed %d: %.3g m\n", static_cast<int>(feed), worst);
    EXPECT_LT(worst, 0.01);
    EXPECT_NEAR(swarm.time(), 10.0, 1e-9);
  }
}

// From a 10 deg roll / 5 deg pitch start the cascade recovers; the trajectory converges as the
// physics step shrinks (controller period fixed), measured against dt = 0.0625 ms.
TEST(DynHover, RecoveryConvergesAsThePhysicsStepShrinks) {
  auto run = [](double dt) {
    SwarmSettings s;
    s.physics_dt = dt;
    RigidBodySwarm swarm(1, s);
    const Eigen::Quaterniond q = Eigen::AngleAxisd(10.0 * M_PI / 180, Eigen::Vector3d::UnitX()) *
                                 Eigen::AngleAxisd(5.0 * M_PI / 180, Eigen::Vector3d::UnitY());
    swarm.reset(column(0, 0, 2), Eigen::Vector4d(q.w(), q.x(), q.y(), q.z()).replicate(1, 1));
    Eigen::Matrix3Xd path(3, 100);
    for (int k = 0; k < 100; ++k) {  // 2 s
      swarm.advance(Eigen::Matrix3Xd::Zero(3, 1), 0.02);
      path.col(k) = swarm.positions().col(0);
    }
    return path;
  };
  const Eigen::Matrix3Xd reference = run(0.0000625);
  double previous = 1e9;
  for (double dt : {0.002, 0.001, 0.0005, 0.00025}) {
    const double err = (run(dt) - reference).colwise().norm().maxCoeff();
    std::printf("physics dt %.5f s: max deviation from the fine run %.3g m\n", dt, err);
    EXPECT_LT(err, 0.6 * previous) << "dt " << dt;  // first order: halves with dt
    previous = err;
  }
  EXPECT_LT(previous, 1e-3);
}

TEST(DynHover, OpenLoopEquilibriumThrustHoldsForTenSeconds) {
  // Controller bypassed: hold mode with zero gains is not available, so check the physics alone:
  // rotors at m g / 4 from rest; mass, gravity, actuator gear and lag must all agree.
  SwarmSettings s;
  s.gains.velocity_gain = 1e-9;
  s.gains.velocity_integral_gain = 0.0;
  s.gains.attitude_frequency = 1e-6;
  s.gains.yaw_frequency = 1e-6;
  RigidBodySwarm swarm(1, s);
  swarm.reset(column(0, 0, 1));
  swarm.advance(Eigen::Matrix3Xd::Zero(3, 1), 10.0);
  EXPECT_LT((swarm.positions().col(0) - Eigen::Vector3d(0, 0, 1)).norm(), 1e-6);
}

TEST(DynDisturbances, IntegralActionRejectsConstantWindAndGustsAreSeeded) {
  SwarmSettings s;
  s.disturbances.wind = {2.0, -1.0, 0.0};
  RigidBodySwarm swarm(1, s);
  swarm.reset(column(0, 0, 1));
  swarm.advance(Eigen::Matrix3Xd::Zero(3, 1), 8.0);
  EXPECT_LT(swarm.velocities().col(0).norm(), 0.01) << "velocity loop's integral should cancel the drag";
  // Hold mode (the anchor): drifts under a wind step but comes back.
  swarm.reset(column(0, 0, 1));
  swarm.set_hold(0, true);
  swarm.advance(Eigen::Matrix3Xd::Constant(3, 1, 1.0), 12.0);  // commands ignored while holding
  EXPECT_LT((swarm.positions().col(0) - Eigen::Vector3d(0, 0, 1)).norm(), 0.02);

  SwarmSettings g;
  g.disturbances.gust_stddev = 1.0;
  g.disturbances.position_noise = 0.01;
  g.disturbances.velocity_noise = 0.02;
  g.disturbances.attitude_noise = 0.01;
  g.disturbances.seed = 42;
  auto path = [](const SwarmSettings& settings) {
    RigidBodySwarm w(2, settings);
    Eigen::Matrix3Xd p(3, 2);
    p << 0, 1, 0, 0, 1, 1;
    w.reset(p);
    Eigen::Matrix3Xd out(3, 40);
    for (int k = 0; k < 20; ++k) {
      w.advance(Eigen::Matrix3Xd::Constant(3, 2, 0.3), 0.1);
      out.block(0, 2 * k, 3, 2) = w.positions();
    }
    return out;
  };
  const Eigen::Matrix3Xd a = path(g), b = path(g);
  EXPECT_EQ((a - b).cwiseAbs().maxCoeff(), 0.0) << "same seed 42 must give identical trajectories";
  g.disturbances.seed = 43;
  EXPECT_GT((a - path(g)).cwiseAbs().maxCoeff(), 1e-4) << "another seed must give another trajectory";
}

TEST(DynFeed, PositionModeIntegratesTheCommandsByEulerAtTr) {
  SwarmSettings s;
  s.feed = FeedMode::kPosition;
  s.reference_from_measured = false;  // running sum: exactly the Euler sum of the commands
  RigidBodySwarm swarm(1, s);
  swarm.reset(column(0, 0, 1));
  const Eigen::Vector3d v(0.5, -0.3, 0.2);
  for (int k = 0; k < 40; ++k) swarm.advance(v.replicate(1, 1), 0.1);
  // r(k+1) = r(k) + T_r u: after 4 s, exactly 400 Euler steps of 0.01 s.
  EXPECT_LT((swarm.position_references().col(0) - (Eigen::Vector3d(0, 0, 1) + 4.0 * v)).norm(), 1e-12);
  EXPECT_LT((swarm.positions().col(0) - swarm.position_references().col(0)).norm(), 0.05);

  // From the measured position (default): each period's reference is x(t_k) + T u.
  s.reference_from_measured = true;
  RigidBodySwarm again(1, s);
  again.reset(column(0, 0, 1));
  for (int k = 0; k < 40; ++k) {
    const Eigen::Vector3d start = again.positions().col(0);
    again.advance(v.replicate(1, 1), 0.1);
    ASSERT_LT((again.position_references().col(0) - (start + 0.1 * v)).norm(), 1e-12) << "period " << k;
  }
  EXPECT_LT((again.positions().col(0) - (Eigen::Vector3d(0, 0, 1) + 4.0 * v)).norm(), 0.1);
}

// command_ramp_time (issue 5): within each period the command signal moves linearly from the
// previous command to the new one over tau, then holds. Position feed with a running sum: the
// reference is exactly the Euler sum of that signal, computed here independently.
TEST(DynFeed, CommandRampIsIntegratedExactlyInThePositionReference) {
  SwarmSettings s;
  s.feed = FeedMode::kPosition;
  s.reference_from_measured = false;
  s.command_ramp_time = 0.05;
  RigidBodySwarm swarm(1, s);
  swarm.reset(column(0, 0, 1));
  Eigen::Vector3d expected(0, 0, 1), prev = Eigen::Vector3d::Zero();
  for (int k = 0; k < 30; ++k) {
    const Eigen::Vector3d u(0.2 * std::sin(0.3 * k), 0.1 * (k % 4), -0.05 * (k % 3));
    swarm.advance(u.replicate(1, 1), 0.1);
    for (int m = 0; m < 10; ++m) {  // T_r = 0.01 s: the signal at m T_r, Euler forward
      const double f = std::min(1.0, m * 0.01 / s.command_ramp_time);
      expected += 0.01 * (prev + f * (u - prev));
    }
    ASSERT_LT((swarm.position_references().col(0) - expected).norm(), 1e-12) << "period " << k;
    prev = u;
  }
}

// With a rate-limited command profile (steps of a T, a = 2 m/s^2, as the MPC's acceleration_limit
// gives), the ramp with acceleration feed-forward keeps the vehicle's velocity at each period's
// end close to the command (the MPC's model); held steps lag by the velocity loop (~0.2 s). At
// the profile's corners (the slope jumps by up to 4 m/s^2) the attitude loop needs a few
// periods: the mean error is the figure, the largest is printed.
TEST(DynFeed, CommandRampTracksARateLimitedProfileBetterThanSteps) {
  double mean[2] = {0.0, 0.0}, worst[2] = {0.0, 0.0};
  for (int ramp = 0; ramp < 2; ++ramp) {
    SwarmSettings s;
    s.command_ramp_time = ramp ? 0.1 : 0.0;
    RigidBodySwarm swarm(1, s);
    swarm.reset(column(0, 0, 1));
    Eigen::Vector3d u = Eigen::Vector3d::Zero();
    const int periods = 60;
    for (int k = 0; k < periods; ++k) {
      // Accelerate for 1 s, cruise, brake, reverse: x and y at 2 m/s^2, z at 1 m/s^2.
      const double a = k < 10 ? 2.0 : k < 20 ? 0.0 : k < 40 ? -2.0 : 2.0;
      u += 0.1 * Eigen::Vector3d(a, a, 0.5 * a);
      ASSERT_EQ(swarm.advance(u.replicate(1, 1), 0.1).status, StepStatus::kOk);
      const double e = (swarm.velocities().col(0) - u).cwiseAbs().maxCoeff();
      mean[ramp] += e / periods;
      worst[ramp] = std::max(worst[ramp], e);
    }
  }
  std::printf("|v(t_k+1) - u(k)| on a 2 m/s^2 profile: held steps mean %.3f max %.3f m/s, ramp mean %.3f max %.3f m/s\n",
              mean[0], worst[0], mean[1], worst[1]);
  EXPECT_LT(mean[1], 0.05);
  EXPECT_LT(mean[1], 0.3 * mean[0]);
}

TEST(DynStatus, BadPeriodAndBadCommandsAreStatusesNotExceptions) {
  RigidBodySwarm swarm(2, SwarmSettings{});
  EXPECT_EQ(swarm.advance(Eigen::Matrix3Xd::Zero(3, 2), 0.00015).status, StepStatus::kInvalidPeriod);
  EXPECT_EQ(swarm.advance(Eigen::Matrix3Xd::Zero(3, 2), -1.0).status, StepStatus::kInvalidPeriod);
  EXPECT_EQ(swarm.advance(Eigen::Matrix3Xd::Zero(3, 3), 0.1).status, StepStatus::kInvalidCommand);
  Eigen::Matrix3Xd u = Eigen::Matrix3Xd::Zero(3, 2);
  u(0, 1) = std::nan("");
  u(2, 0) = INFINITY;
  const StepResult r = swarm.advance(u, 0.1);
  EXPECT_EQ(r.status, StepStatus::kOk);
  EXPECT_EQ(r.nonfinite_commands, 2);
  EXPECT_TRUE(swarm.positions().allFinite());
}

}  // namespace
}  // namespace fmpc::dyn
