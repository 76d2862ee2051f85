// Steady-state control steps do not allocate: global operator new is counted in this TU.
#include "harness.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <utility>

namespace {
std::atomic<long> g_allocations{0};
}

void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, std::align_val_t a) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::aligned_alloc(static_cast<std::size_t>(a), ((n + static_cast<std::size_t>(a) - 1) / static_cast<std::size_t>(a)) * static_cast<std::size_t>(a))) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace fmpc {
namespace {

TEST(Allocations, NoneOver1000SteadyStateSteps) {
  // Four quadcopters crossing with a column, workspace and connectivity: the solver path, the
  // screening and the soft terms all run. Counted after a 20-step warm-up.
  const std::pair<Formulation, int> cases[] = {{Formulation::kRobust, 15}, {Formulation::kPaper, 15}, {Formulation::kPaper, 25}};
  for (auto [form, hp] : cases) {
    ControllerSettings s;
    s.apply_formulation_defaults(form);
    s.prediction_horizon = hp;
    s.connectivity.max_distance = 3.2;
    s.workspace.enabled = true;
    s.workspace.min = Eigen::Vector3d(-0.5, -0.5, 0.0);
    s.workspace.max = Eigen::Vector3d(2.5, 2.5, 3.0);
    testing::Scenario sc = testing::diagonal_cross(s, 0.01, 3);
    sc.obstacles = {Obstacle::cylinder(Eigen::Vector2d(1.0, 1.5), 0.1)};
    const long at_setup = g_allocations.load();
    testing::Loop loop(sc);
    EXPECT_GT(g_allocations.load(), at_setup) << "the counter must see the setup's allocations";
    testing::Outcome out;
    for (int k = 0; k < 20; ++k) loop.step(k, out);
    const long before = g_allocations.load();
    for (int k = 20; k < 270; ++k) loop.step(k, out);  // 250 steps x 4 quadcopters = 1000 control steps
    const long during = g_allocations.load() - before;
    EXPECT_EQ(during, 0) << to_string(form) << " Hp " << hp;
    EXPECT_TRUE(out.finite);
    // Many of the paper formulation's steps here are relaxed (issue 4 fast path: certificates,
    // relaxed QP first, remembered active sets, slack variables changing the QP size): some at
    // Hp 15, most at Hp 25.
    std::printf("%s Hp %d: %d relaxed, %d fallback of %d control steps\n", to_string(form), hp, out.relaxed, out.fallback, 270 * 4);
    if (form == Formulation::kPaper) {
      EXPECT_GT(out.relaxed, hp == 15 ? 20 : 100);
    }
  }
}

}  // namespace
}  // namespace fmpc
