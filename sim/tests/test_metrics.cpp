// Metrics on a hand-made trajectory whose every number is worked out by hand below.
#include <fmpc/sim/metrics.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

namespace fmpc::sim {
namespace {

Scenario two_agents() {
  Scenario s;
  s.source = "metrics";
  s.agents = {{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, 0), true},
              {Eigen::Vector3d(4, 0, 0), Eigen::Vector3d(1, 0, 0), true}};
  s.adjacency = complete_graph(2);
  s.controller.collision.safety_distance = 0.5;
  s.controller.connectivity.max_distance = 3.0;
  s.success.formation_tolerance = 0.05;
  s.obstacles = {Obstacle::cylinder(Eigen::Vector2d(0, 0.6), 0.2)};  // agent 0 always 0.4 from it
  return s;
}

Trajectory record(const std::vector<Eigen::Vector3d>& x1) {
  Trajectory t;
  t.agents = 2;
  float us = 1.0f;
  for (size_t r = 0; r < x1.size(); ++r) {
    t.step.push_back(static_cast<int>(r));
    t.time.push_back(0.1 * static_cast<double>(r));
    t.position.push_back(Eigen::Vector3d::Zero());
    t.position.push_back(x1[r]);
    t.command.push_back(Eigen::Vector3d(0.1 * static_cast<double>(r), 0, 0));
    t.command.push_back(Eigen::Vector3d::Zero());
    t.status.push_back(AgentStatus::kOptimal);
    t.status.push_back(r == 1 ? AgentStatus::kRelaxed : AgentStatus::kOptimal);
    t.solve_us.push_back(us++);
    t.solve_us.push_back(us++);
  }
  return t;
}

TEST(Metrics, HandMadeTrajectory) {
  const Scenario s = two_agents();
  const std::vector<Eigen::Vector3d> x1 = {{4, 0, 0}, {0.3, 0, 5}, {1.02, 0, 0}, {1.0, 0, 0}};
  const Summary m = summarize(s, record(x1));
  EXPECT_EQ(m.steps, 4);
  // Formation error |x0 - (x1 - d1)|: 3, 5.05, 0.02, 0 -> within 0.05 from record 2 on.
  ASSERT_TRUE(m.converged_step.has_value());
  EXPECT_EQ(*m.converged_step, 2);
  EXPECT_NEAR(m.final_formation_error, 0.0, 1e-12);
  // x-y plane: 4, 0.3, 1.02, 1.0.
  ASSERT_TRUE(m.min_agent_distance);
  EXPECT_NEAR(*m.min_agent_distance, 0.3, 1e-12);
  ASSERT_TRUE(m.min_obstacle_clearance);
  EXPECT_NEAR(*m.min_obstacle_clearance, 0.4, 1e-12);
  // Agent 0 is 0.4 from the column at all 4 records; agent 1 is within D of agent 0 at record 1.
  EXPECT_EQ(m.collisions, 5);
  // 3-D edge lengths 4, sqrt(0.09 + 25), 1.02, 1.0: two above E = 3.
  EXPECT_EQ(m.connectivity_violations, 2);
  ASSERT_TRUE(m.max_edge_distance);
  EXPECT_NEAR(*m.max_edge_distance, std::sqrt(25.09), 1e-12);
  EXPECT_FALSE(m.success);
  // Solve times 1..8: nearest-rank median 4, p99 8, max 8.
  EXPECT_DOUBLE_EQ(m.solve_us.median, 4.0);
  EXPECT_DOUBLE_EQ(m.solve_us.p99, 8.0);
  EXPECT_DOUBLE_EQ(m.solve_us.max, 8.0);
  EXPECT_EQ(m.statuses.at("optimal"), 7);
  EXPECT_EQ(m.statuses.at("relaxed"), 1);
  EXPECT_NEAR(m.path_length[0], 0.0, 1e-12);
  EXPECT_NEAR(m.path_length[1], std::sqrt(3.7 * 3.7 + 25) + std::sqrt(0.72 * 0.72 + 25) + 0.02, 1e-9);
  // Agent 0's command grows by 0.1 per record, agent 1's is constant: RMS sqrt((3 * 0.01 + 0) / 6).
  EXPECT_NEAR(m.command_roughness, std::sqrt(0.03 / 6.0), 1e-12);
}

TEST(Metrics, ConnectivityOffAndSuccess) {
  Scenario s = two_agents();
  s.obstacles.clear();
  s.controller.connectivity.constraints = ConstraintMode::kNone;
  const Summary m = summarize(s, record({{4, 0, 0}, {2, 0, 0}, {1.0, 0, 0}}));
  EXPECT_EQ(m.connectivity_violations, 0);  // not counted when connectivity is off
  EXPECT_FALSE(m.min_obstacle_clearance.has_value());
  EXPECT_EQ(m.collisions, 0);
  EXPECT_TRUE(m.success);
  EXPECT_EQ(*m.converged_step, 2);
}

TEST(Metrics, NotConvergedAtTheEnd) {
  Scenario s = two_agents();
  s.obstacles.clear();
  const Summary m = summarize(s, record({{1.0, 0, 0}, {1.2, 0, 0}}));
  EXPECT_FALSE(m.converged_step.has_value());  // within tolerance at first, not at the end
  EXPECT_FALSE(m.success);
}

TEST(Metrics, CsvFormat) {
  const std::string csv = trajectory_csv(record({{4, 0, 0}, {0.3, 0, 5}}));
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "step,t,agent,x,y,z,ux,uy,uz,status,solve_us");
  std::getline(in, line);
  EXPECT_EQ(line, "0,0.0000,0,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,optimal,1.0");
  std::getline(in, line);
  EXPECT_EQ(line, "0,0.0000,1,4.000000,0.000000,0.000000,0.000000,0.000000,0.000000,optimal,2.0");
  std::getline(in, line);
  std::getline(in, line);
  EXPECT_EQ(line, "1,0.1000,1,0.300000,0.000000,5.000000,0.000000,0.000000,0.000000,relaxed,4.0");
  EXPECT_FALSE(std::getline(in, line));
}

}  // namespace
}  // namespace fmpc::sim
