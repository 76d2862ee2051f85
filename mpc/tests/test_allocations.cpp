// Steady-state control steps do not allocate: every heap allocation of this executable is counted
// (fmpc::heap_count interposes malloc, so Eigen's and operator new's are both seen).
#include "harness.hpp"

#include <fmpc/testing/heap_count.hpp>
#include <gtest/gtest.h>

#include <cstdio>
#include <utility>

namespace fmpc {
namespace {

TEST(Allocations, NoneOver1000SteadyStateSteps) {
  if (!testing::heap_allocations_counted()) GTEST_SKIP() << "allocator not interposed (sanitizer build)";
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
    const long at_setup = testing::heap_allocations();
    testing::Loop loop(sc);
    EXPECT_GT(testing::heap_allocations(), at_setup) << "the counter must see the setup's allocations";
    testing::Outcome out;
    for (int k = 0; k < 20; ++k) loop.step(k, out);
    const long before = testing::heap_allocations();
    for (int k = 20; k < 270; ++k) loop.step(k, out);  // 250 steps x 4 quadcopters = 1000 control steps
    const long during = testing::heap_allocations() - before;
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
