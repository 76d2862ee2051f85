// advance() allocates nothing in steady state: counts every heap allocation (fmpc::heap_count
// interposes malloc: operator new, Eigen and MuJoCo's own allocator) during steps with every
// feature on.
#include "fmpc/dyn/rigid_body_swarm.hpp"

#include <fmpc/testing/heap_count.hpp>
#include <gtest/gtest.h>

namespace fmpc::dyn {
namespace {

TEST(DynAllocation, AdvanceDoesNotAllocate) {
  if (!fmpc::testing::heap_allocations_counted()) GTEST_SKIP() << "allocator not interposed (sanitizer build)";
  for (int variant = 0; variant < 4; ++variant) {
    const FeedMode feed = variant % 2 ? FeedMode::kPosition : FeedMode::kVelocity;
    SwarmSettings s;
    s.feed = feed;
    s.command_ramp_time = variant >= 2 ? 0.1 : 0.0;  // command shaping on / off
    s.disturbances.wind = {1, 0, 0};
    s.disturbances.gust_stddev = 0.5;
    s.disturbances.position_noise = 0.01;
    s.disturbances.velocity_noise = 0.01;
    s.disturbances.attitude_noise = 0.01;
    RigidBodySwarm swarm(4, s);
    swarm.reset(Eigen::Matrix3Xd::Random(3, 4) + Eigen::Matrix3Xd::Constant(3, 4, 2.0));
    swarm.set_hold(3, true);
    Eigen::Matrix3Xd u = Eigen::Matrix3Xd::Constant(3, 4, 0.5);
    swarm.advance(u, 0.1);  // warm-up
    const long before = fmpc::testing::heap_allocations();
    for (int k = 0; k < 20; ++k) {
      u(0, 0) = 0.05 * k;  // changing commands: the ramp moves
      swarm.advance(u, 0.1);
    }
    EXPECT_EQ(fmpc::testing::heap_allocations() - before, 0) << "feed mode " << static_cast<int>(feed) << ", ramp " << s.command_ramp_time;
  }
  // The counter works: a swarm's setup allocates.
  const long before = fmpc::testing::heap_allocations();
  { RigidBodySwarm other(1, SwarmSettings{}); }
  EXPECT_GT(fmpc::testing::heap_allocations() - before, 0);
}

}  // namespace
}  // namespace fmpc::dyn
