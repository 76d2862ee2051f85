// The rigid-body plant behind the simulator (dyn/ + sim/): the dynamics keys, the plant's
// outputs, and the paper's experiments flown with MuJoCo rigid bodies, checked from the
// trajectory (distances, links, formation) rather than from the summary alone.
#include <fmpc/sim/metrics.hpp>
#include <fmpc/sim/mujoco_plant.hpp>
#include <fmpc/sim/paths.hpp>
#include <fmpc/sim/scenario.hpp>
#include <fmpc/sim/simulator.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

namespace fmpc::sim {
namespace {

const char* kBase = R"(name: t
dt: 0.1
duration: 3
agents:
  - {position: [0, 0, 1], displacement: [0, 0, 0]}
  - {position: [2, 0, 1], displacement: [1, 0, 0], controlled: false}
graph: complete
)";

std::string error_of(const std::string& dynamics) {
  try {
    parse_scenario(std::string(kBase) + "dynamics: " + dynamics + "\n", "t.yaml");
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

TEST(MujocoScenario, KeysAreReadAndBadOnesNamedWithFileAndKey) {
  const Scenario sc = parse_scenario(std::string(kBase) +
                                         "dynamics: {model: mujoco, feed: position, physics_dt: 0.0005, "
                                         "vehicle: {mass: 0.6, inertia: [0.002, 0.002, 0.0035]}, "
                                         "gains: {velocity_gain: 4}, disturbances: {wind: [1, 0, 0], seed: 9}}\n",
                                     "t.yaml");
  const dyn::SwarmSettings s = mujoco_settings(sc);
  EXPECT_EQ(s.feed, dyn::FeedMode::kPosition);
  EXPECT_DOUBLE_EQ(s.physics_dt, 0.0005);
  EXPECT_DOUBLE_EQ(s.vehicle.mass, 0.6);
  EXPECT_DOUBLE_EQ(s.vehicle.inertia.z(), 0.0035);
  EXPECT_DOUBLE_EQ(s.gains.velocity_gain, 4.0);
  EXPECT_DOUBLE_EQ(s.disturbances.wind.x(), 1.0);
  EXPECT_EQ(s.disturbances.seed, 9u);
  EXPECT_EQ(mujoco_settings(parse_scenario(std::string(kBase) + "seed: 4\ndynamics: {model: mujoco}\n", "t.yaml"))
                .disturbances.seed,
            4u);  // defaults to the scenario's seed

  EXPECT_NE(error_of("{model: mujoco, fed: position}").find("t.yaml: dynamics: unknown key 'fed' (did you mean 'feed'?)"),
            std::string::npos) << error_of("{model: mujoco, fed: position}");
  EXPECT_NE(error_of("{model: mujoco, vehicle: {mass: -1}}").find("t.yaml: dynamics.vehicle.mass: -1 must be positive"),
            std::string::npos) << error_of("{model: mujoco, vehicle: {mass: -1}}");
  EXPECT_NE(error_of("{model: mujoco, feed: speed}").find("t.yaml: dynamics.feed:"), std::string::npos);
  EXPECT_NE(error_of("{model: mujoco, physics_dt: 0.003, control_dt: 0.003, reference_period: 0.003}").find("dynamics.physics_dt: 0.003 must divide dt (0.1)"),
            std::string::npos) << error_of("{model: mujoco, physics_dt: 0.003, control_dt: 0.003, reference_period: 0.003}");
  EXPECT_NE(error_of("{model: mujoco, gains: {velocity_gain: .nan}}").find("dynamics.gains.velocity_gain"),
            std::string::npos);
  EXPECT_NE(error_of("{model: mujoco, vehicle: {rotor_thrust_max: 1}}").find("cannot lift"), std::string::npos);
}

TEST(MujocoPlantTest, AnchorHoldsCommandsMoveAndVehiclesCsvHasEveryStep) {
  Scenario sc = parse_scenario(std::string(kBase) + "dynamics: {model: mujoco}\n", "t.yaml");
  Simulator sim(sc);
  const Trajectory& tr = sim.run();
  ASSERT_EQ(tr.records(), sc.steps() + 1);
  // The anchor (uncontrolled) hovers where it started; agent 0 moved toward its place.
  EXPECT_LT((tr.x(tr.records() - 1, 1) - Eigen::Vector3d(2, 0, 1)).norm(), 0.01);
  EXPECT_GT((tr.x(tr.records() - 1, 0) - Eigen::Vector3d(0, 0, 1)).norm(), 0.1);
  const auto dir = std::filesystem::temp_directory_path() / "fmpc_mujoco_plant_test";
  std::filesystem::create_directories(dir);
  sim.plant().write_outputs(dir.string());
  std::ifstream in(dir / "vehicles.csv");
  std::string header, line;
  std::getline(in, header);
  EXPECT_EQ(header, "step,t,agent,qw,qx,qy,qz,roll_deg,pitch_deg,tilt_deg,f0,f1,f2,f3,vx,vy,vz,wind_x,wind_y,wind_z,saturated");
  int rows = 0;
  double max_thrust = 0.0;
  while (std::getline(in, line)) {
    ++rows;
    double v[21];
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf", &v[0],
                          &v[1], &v[2], &v[3], &v[4], &v[5], &v[6], &v[7], &v[8], &v[9], &v[10], &v[11], &v[12], &v[13],
                          &v[14], &v[15], &v[16], &v[17], &v[18], &v[19], &v[20]),
              21);
    EXPECT_NEAR(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6], 1.0, 1e-5);  // unit quaternion
    for (int k = 10; k < 14; ++k) max_thrust = std::max(max_thrust, v[k]);
  }
  EXPECT_EQ(rows, (sc.steps() + 1) * sc.size());
  EXPECT_LE(max_thrust, 2.5 + 1e-4);
  EXPECT_GT(max_thrust, 1.2263 + 0.01);  // agent 0 accelerated
  std::filesystem::remove_all(dir);
}

// ---- The paper's experiments with rigid bodies, checked from the trajectory itself. ----

struct Outcome {
  double final_formation_error = 0.0;   //!< [m] at the last record
  int converged_record = -1;            //!< first record from which the error stays within tolerance
  double converged_time = -1.0;         //!< its time [s] (-1: not converged)
  double min_agent = 1e9;               //!< [m] in the collision plane
  double min_obstacle = 1e9;            //!< [m] clearance in the collision plane
  double max_edge = 0.0;                //!< [m] 3-D, over graph edges
  double below_d_time = 0.0;            //!< [s] time with some pair closer than D
};

Outcome outcome_of(const Scenario& sc, const Trajectory& tr) {
  Outcome o;
  const int n = sc.size();
  const bool planar = sc.planar();
  const double d = sc.controller.collision.safety_distance;
  std::vector<Eigen::Vector3d> x(static_cast<std::size_t>(n));
  for (int r = 0; r < tr.records(); ++r) {
    for (int i = 0; i < n; ++i) x[static_cast<std::size_t>(i)] = tr.x(r, i);
    bool below = false;
    for (int i = 0; i < n; ++i) {
      for (int j = i + 1; j < n; ++j) {
        const Eigen::Vector3d diff = tr.x(r, i) - tr.x(r, j);
        const double dij = plane_distance(tr.x(r, i), tr.x(r, j), planar);
        o.min_agent = std::min(o.min_agent, dij);
        below = below || dij < d;
        if (sc.adjacency(i, j) != 0 || sc.adjacency(j, i) != 0) o.max_edge = std::max(o.max_edge, diff.norm());
      }
      for (const Obstacle& ob : sc.obstacles) o.min_obstacle = std::min(o.min_obstacle, clearance(ob, tr.x(r, i), planar));
    }
    if (below && r > 0) o.below_d_time += tr.time[static_cast<std::size_t>(r)] - tr.time[static_cast<std::size_t>(r - 1)];
    const double e = formation_error(x, sc.agents);
    if (e <= sc.success.formation_tolerance) {
      if (o.converged_record < 0) o.converged_record = r;
    } else {
      o.converged_record = -1;
    }
    o.final_formation_error = e;
  }
  if (o.converged_record >= 0) o.converged_time = tr.time[static_cast<std::size_t>(o.converged_record)];
  return o;
}

double max_deviation(const Trajectory& a, const Trajectory& b) {
  double m = 0.0;
  const int records = std::min(a.records(), b.records());
  for (int r = 0; r < records; ++r)
    for (int i = 0; i < a.agents; ++i) m = std::max(m, (a.x(r, i) - b.x(r, i)).norm());
  return m;
}

void print(const char* what, const Scenario& sc, const Outcome& o) {
  std::printf("%-34s converged %6.1f s, final error %.4f m, min agent %.3f m (D %.2f, %.1f s below), "
              "min obstacle %.3f m, max edge %.3f m (E %.2f)\n",
              what, o.converged_time, o.final_formation_error, o.min_agent,
              sc.controller.collision.safety_distance, o.below_d_time, o.min_obstacle, o.max_edge,
              sc.controller.connectivity.max_distance);
}

Scenario with_dynamics(Scenario sc, const std::string& yaml) {
  sc.dynamics.model = "mujoco";
  sc.dynamics.options_yaml = yaml;
  validate_scenario(sc);
  return sc;
}

// Sec. 4.2 / Fig. 7-10: the Gazebo experiment flown by rigid bodies, fed as the paper fed RotorS
// (velocities Euler-integrated at T_r = 0.01 s into position references) and with velocity
// setpoints, compared with the kinematic run. The comparison needs a controller that succeeds
// kinematically (the stub consensus law of the first days does not: the test then skips).
//
// Findings (docs/dynamics.md, "Kinematic versus rigid body"): with the paper's velocity limit of
// 5 m/s the formation is reached but D is briefly violated (as the paper saw in Gazebo) and the
// column's clearance too; the bounds below guard that outcome against regressions. With the
// commands limited to 1 m/s, within what the low-level loop tracks, every constraint holds.
TEST(RigidBodyExperiments, GazeboColumnKinematicVersusRigidBody) {
  const Scenario kin = load_scenario(source_path("scenarios/gazebo_column.yaml"));
  const double d = kin.controller.collision.safety_distance, e = kin.controller.connectivity.max_distance;
  Simulator ks(kin);
  const Trajectory kt = ks.run();
  const Outcome ko = outcome_of(kin, kt);
  print("kinematic (Eq. 6), |u| <= 5", kin, ko);
  if (ko.converged_record < 0 || ko.min_agent < d || ko.min_obstacle < d || ko.max_edge > e)
    GTEST_SKIP() << "the kinematic run itself does not succeed with this controller";
  for (const char* feed : {"position", "velocity"}) {
    const Scenario sc = with_dynamics(kin, std::string("{feed: ") + feed + "}");
    Simulator rs(sc);
    const Trajectory rt = rs.run();
    const Outcome ro = outcome_of(sc, rt);
    print((std::string("rigid body, ") + feed + " feed, |u| <= 5").c_str(), sc, ro);
    std::printf("%-34s max distance from the kinematic run %.3f m\n", "", max_deviation(kt, rt));
    EXPECT_GE(ro.converged_record, 0) << feed << ": formation not reached";
    EXPECT_LE(ro.final_formation_error, sc.success.formation_tolerance) << feed;
    // Regression bounds on the documented violations (not the paper's guarantees).
    EXPECT_GE(ro.min_agent, 0.5 * d) << feed;
    EXPECT_LE(ro.below_d_time, 3.0) << feed;
    EXPECT_LE(ro.max_edge, 1.2 * e) << feed;
  }
  Scenario slow = kin;
  slow.controller.velocity_min = Eigen::Vector3d::Constant(-1.0);
  slow.controller.velocity_max = Eigen::Vector3d::Constant(1.0);
  for (const char* feed : {"position", "velocity"}) {
    const Scenario sc = with_dynamics(slow, std::string("{feed: ") + feed + "}");
    Simulator rs(sc);
    const Trajectory rt = rs.run();
    const Outcome ro = outcome_of(sc, rt);
    print((std::string("rigid body, ") + feed + " feed, |u| <= 1").c_str(), sc, ro);
    EXPECT_GE(ro.converged_record, 0) << feed << ": formation not reached";
    EXPECT_GE(ro.min_agent, d) << feed << ": two quadcopters closer than D";
    EXPECT_GE(ro.min_obstacle, d) << feed << ": a quadcopter closer than D to the column";
    EXPECT_LE(ro.max_edge, e) << feed << ": a link longer than E";
  }
}

// Between two records r, r+1 (dt apart): positions by cubic Hermite interpolation from the
// recorded positions and velocities (rigid bodies; error h^4/384 max |x^(4)|, below 1 mm here),
// or linear (kinematic: the velocity is constant within a step). Every bound of the strict test
// is checked at 10 points per step, not only at the records.
struct Dense {
  double min_agent = 1e9, min_obstacle = 1e9, max_edge = 0.0;
};
Dense dense_outcome(const Scenario& sc, const Trajectory& tr, const MujocoPlant* plant) {
  Dense o;
  const int n = sc.size();
  const bool planar = sc.planar();
  const double h = sc.dt;
  std::vector<Eigen::Vector3d> x(static_cast<std::size_t>(n));
  for (int r = 0; r + 1 < tr.records(); ++r)
    for (int s = 0; s < 10; ++s) {
      const double t = s / 10.0;
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector3d p0 = tr.x(r, i), p1 = tr.x(r + 1, i);
        if (plant == nullptr) {
          x[static_cast<std::size_t>(i)] = (1 - t) * p0 + t * p1;
        } else {
          const Eigen::Vector3d v0 = plant->recorded_velocity(r, i), v1 = plant->recorded_velocity(r + 1, i);
          const double h00 = 2 * t * t * t - 3 * t * t + 1, h10 = t * t * t - 2 * t * t + t;
          const double h01 = -2 * t * t * t + 3 * t * t, h11 = t * t * t - t * t;
          x[static_cast<std::size_t>(i)] = h00 * p0 + h10 * h * v0 + h01 * p1 + h11 * h * v1;
        }
      }
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector3d& xi = x[static_cast<std::size_t>(i)];
        for (const Obstacle& ob : sc.obstacles) o.min_obstacle = std::min(o.min_obstacle, clearance(ob, xi, planar));
        for (int j = i + 1; j < n; ++j) {
          const Eigen::Vector3d diff = xi - x[static_cast<std::size_t>(j)];
          o.min_agent = std::min(o.min_agent, plane_distance(xi, x[static_cast<std::size_t>(j)], planar));
          if (sc.adjacency(i, j) != 0 || sc.adjacency(j, i) != 0) o.max_edge = std::max(o.max_edge, diff.norm());
        }
      }
    }
  return o;
}

// Issue 5: the Gazebo experiment at the paper's velocity limit (5 m/s) with the input-rate limit
// (controller.acceleration_limit: 2 m/s^2) and the command ramp with acceleration feed-forward
// (dynamics.command_ramp_time: 0.1 s), scenarios/gazebo_column_mujoco.yaml. Strict: formation
// reached, nobody closer than D to another or to the column, no link longer than E, every step
// optimal, for the kinematic run with the same controller keys and for rigid bodies in both
// feeds, checked at the records and between them. The printout is docs/dynamics.md's table.
TEST(RigidBodyExperiments, GazeboColumnAtFiveMetresPerSecondWithRateLimitKeepsDAndE) {
  const Scenario rb = load_scenario(source_path("scenarios/gazebo_column_mujoco.yaml"));
  const double d = rb.controller.collision.safety_distance, e = rb.controller.connectivity.max_distance;
  ASSERT_TRUE(rb.controller.rate_limited());
  ASSERT_EQ(rb.controller.velocity_max.x(), 5.0);
  const double a_max = rb.controller.acceleration_max.x();
  Scenario kin = rb;
  kin.dynamics.model = "kinematic";
  kin.dynamics.options_yaml.clear();
  validate_scenario(kin);
  Simulator ks(kin);
  const Trajectory kt = ks.run();
  struct Run {
    std::string name;
    Scenario sc;
  };
  const std::vector<Run> runs = {{"kinematic, |u| <= 5, rate-limited", kin},
                                 {"rigid body, velocity feed, rate-limited", rb},
                                 {"rigid body, position feed, rate-limited", with_dynamics(rb, "{feed: position, command_ramp_time: 0.1}")}};
  for (const Run& run : runs) {
    Simulator s(run.sc);
    const Trajectory tr = s.run();
    const Outcome o = outcome_of(run.sc, tr);
    const auto* plant = dynamic_cast<const MujocoPlant*>(&s.plant());
    const Dense dn = dense_outcome(run.sc, tr, plant);
    print(run.name.c_str(), run.sc, o);
    double peak_speed = 0.0, worst_rate = 0.0;
    for (int r = 0; r + 1 < tr.records(); ++r)
      for (int i = 0; i < run.sc.size(); ++i) {
        peak_speed = std::max(peak_speed, (tr.x(r + 1, i) - tr.x(r, i)).norm() / run.sc.dt);
        const Eigen::Vector3d prev = r > 0 ? tr.u(r - 1, i) : Eigen::Vector3d::Zero();
        worst_rate = std::max(worst_rate, (tr.u(r, i) - prev).cwiseAbs().maxCoeff() / run.sc.dt);
      }
    std::printf("%-34s between records: min agent %.3f m, min obstacle %.3f m, max edge %.3f m; peak speed %.2f m/s, "
                "largest command change %.3f m/s^2, max distance from the kinematic run %.3f m\n",
                "", dn.min_agent, dn.min_obstacle, dn.max_edge, peak_speed, worst_rate, max_deviation(kt, tr));
    EXPECT_GE(o.converged_record, 0) << run.name << ": formation not reached";
    EXPECT_LE(o.final_formation_error, run.sc.success.formation_tolerance) << run.name;
    EXPECT_GE(std::min(o.min_agent, dn.min_agent), d) << run.name << ": two quadcopters closer than D";
    EXPECT_GE(std::min(o.min_obstacle, dn.min_obstacle), d) << run.name << ": a quadcopter closer than D to the column";
    EXPECT_LE(std::max(o.max_edge, dn.max_edge), e) << run.name << ": a link longer than E";
    EXPECT_LE(worst_rate, a_max + 1e-6) << run.name << ": a command change beyond the rate limit";
    int not_optimal = 0;
    for (int r = 0; r + 1 < tr.records(); ++r)
      for (int i = 0; i < run.sc.size(); ++i) not_optimal += tr.s(r, i) != AgentStatus::kOptimal;
    EXPECT_EQ(not_optimal, 0) << run.name << ": relaxed or fallback steps";
  }
}

// Sec. 4.3.1 / Fig. 14-17: three Bebops, the anchor hovering uncontrolled, with a little wind.
TEST(RigidBodyExperiments, BebopWithHoveringAnchorInLightWind) {
  const Scenario kin = load_scenario(source_path("scenarios/bebop.yaml"));
  const Scenario sc = with_dynamics(
      kin, "{feed: velocity, disturbances: {wind: [0.3, 0.2, 0], gust_stddev: 0.2, gust_time_constant: 2, "
           "position_noise: 0.002, velocity_noise: 0.01}}");
  Simulator rs(sc);
  const Trajectory rt = rs.run();
  const Outcome ro = outcome_of(sc, rt);
  print("bebop, rigid body, wind 0.36 m/s", sc, ro);
  int anchor = -1;
  for (int i = 0; i < sc.size(); ++i)
    if (!sc.agents[static_cast<std::size_t>(i)].controlled) anchor = i;
  ASSERT_GE(anchor, 0);
  double drift = 0.0;
  for (int r = 0; r < rt.records(); ++r)
    drift = std::max(drift, (rt.x(r, anchor) - sc.agents[static_cast<std::size_t>(anchor)].position).norm());
  std::printf("anchor drift (hover control against wind and gusts): max %.4f m\n", drift);
  EXPECT_GT(drift, 1e-4) << "the wind should move the anchor a little";
  EXPECT_LT(drift, 0.05);
  if (ro.converged_record < 0 && outcome_of(kin, Simulator(kin).run()).converged_record < 0)
    GTEST_SKIP() << "the kinematic run itself does not converge with this controller";
  EXPECT_GE(ro.converged_record, 0) << "formation not reached";
  EXPECT_GE(ro.min_agent, sc.controller.collision.safety_distance);
}

}  // namespace
}  // namespace fmpc::sim
