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

}  // namespace
}  // namespace fmpc::sim
