// advance() allocates nothing in steady state: counts C++ heap allocations (global operator new)
// and MuJoCo's (mju_user_malloc) during steps with every feature on.
#include "fmpc/dyn/rigid_body_swarm.hpp"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <atomic>
#include <cstdlib>
#include <new>

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
void* counted(std::size_t n) {
  if (g_counting.load()) g_allocations.fetch_add(1);
  void* p = std::malloc(n == 0 ? 1 : n);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* mujoco_malloc(std::size_t n) {
  if (g_counting.load()) g_allocations.fetch_add(1);
  return std::aligned_alloc(64, (n + 63) / 64 * 64);
}
void mujoco_free(void* p) { std::free(p); }
}  // namespace

void* operator new(std::size_t n) { return counted(n); }
void* operator new[](std::size_t n) { return counted(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace fmpc::dyn {
namespace {

TEST(DynAllocation, AdvanceDoesNotAllocate) {
  mju_user_malloc = mujoco_malloc;
  mju_user_free = mujoco_free;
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
    g_allocations = 0;
    g_counting = true;
    for (int k = 0; k < 20; ++k) {
      u(0, 0) = 0.05 * k;  // changing commands: the ramp moves
      swarm.advance(u, 0.1);
    }
    g_counting = false;
    EXPECT_EQ(g_allocations.load(), 0) << "feed mode " << static_cast<int>(feed) << ", ramp " << s.command_ramp_time;
  }
  // The counter works: a swarm's setup allocates.
  g_allocations = 0;
  g_counting = true;
  { RigidBodySwarm other(1, SwarmSettings{}); }
  g_counting = false;
  EXPECT_GT(g_allocations.load(), 0);
  mju_user_malloc = nullptr;
  mju_user_free = nullptr;
}

}  // namespace
}  // namespace fmpc::dyn
