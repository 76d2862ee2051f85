// Steady-state swarm steps allocate nothing (STYLE.md 1, issue 4 section 4). Every heap
// allocation of this executable (fmpc::heap_count interposes malloc: operator new, Eigen and the
// worker threads included) is counted while a generated swarm flies.
#include <fmpc/sim/simulator.hpp>
#include <fmpc/sim/swarm.hpp>
#include <fmpc/testing/heap_count.hpp>

#include <gtest/gtest.h>

#include <Eigen/Core>

namespace fmpc::sim {
namespace {

long allocations_over_steps(bool record, int threads, bool second_pass, bool mission = false) {
  SwarmSpec spec;
  spec.agents = 200;  // > 32: the spatial grid is used; columns: the obstacle grid too
  Scenario s = make_swarm(spec);
  s.duration = 100.0;
  s.second_pass = second_pass;
  if (mission) {  // issue 14: a leader flying waypoints while the steps are counted (events: at setup, at 0)
    s.mission.enabled = s.mission.has_leader = true;
    s.mission.leader.position = default_leader_position(s);
    s.mission.leader.speed = 0.2;
    const Eigen::Vector3d p = s.mission.leader.position;
    s.mission.events.push_back({0.0, MissionEvent::Kind::kWaypoints, {p + Eigen::Vector3d(5, 0, 0), p + Eigen::Vector3d(5, 5, 0)}, {}, {}});
  }
  SimulatorOptions opt;
  opt.record = record;
  opt.threads = threads;
  Simulator sim(s, opt);
  for (int k = 0; k < 20; ++k) sim.step();  // warm up: buffers and controllers reach their sizes
  const long before = testing::heap_allocations();
  for (int k = 0; k < 50; ++k) sim.step();
  return testing::heap_allocations() - before;
}

TEST(SwarmAllocations, NoneInSteadyState) {
  if (!testing::heap_allocations_counted()) GTEST_SKIP() << "allocator not interposed (sanitizer build)";
  EXPECT_EQ(allocations_over_steps(false, 1, false), 0);
  EXPECT_EQ(allocations_over_steps(true, 1, false), 0) << "recording writes into reserved buffers";
  EXPECT_EQ(allocations_over_steps(false, 2, false), 0) << "two worker threads";
  EXPECT_EQ(allocations_over_steps(false, 1, true), 0) << "second pass";
  EXPECT_EQ(allocations_over_steps(true, 2, false, true), 0) << "a mission: the leader moving along waypoints";
}

TEST(SwarmAllocations, CounterWorks) {
  if (!testing::heap_allocations_counted()) GTEST_SKIP() << "allocator not interposed (sanitizer build)";
  const long before = testing::heap_allocations();
  Eigen::VectorXd e = Eigen::VectorXd::Ones(50);  // Eigen calls malloc itself, not operator new
  asm volatile("" : : "g"(e.data()) : "memory");  // the allocation escapes: it cannot be elided
  const long eigen = testing::heap_allocations() - before;
  std::vector<int> v(100, 1);
  asm volatile("" : : "g"(v.data()) : "memory");
  EXPECT_GE(eigen, 1) << "Eigen's allocation is seen";
  EXPECT_GE(testing::heap_allocations() - before, eigen + 1) << "operator new's allocation is seen";
}

}  // namespace
}  // namespace fmpc::sim
