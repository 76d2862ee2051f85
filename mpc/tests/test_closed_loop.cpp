// Closed-loop experiments of the paper's Sec. 4.1 with the small lockstep harness (harness.hpp).
#include "harness.hpp"

#include <gtest/gtest.h>

#include <cstdio>

namespace fmpc {
namespace {

ControllerSettings swap_settings(Formulation form, Architecture arch, ConstraintMode collision) {
  ControllerSettings s;
  s.apply_formulation_defaults(form);
  s.architecture = arch;
  s.period = 0.1;
  s.prediction_horizon = 15;
  s.control_horizon = 10;
  s.collision.safety_distance = 0.5;
  s.collision.constraints = collision;
  s.connectivity.constraints = ConstraintMode::kNone;  // Sec. 4.1: collision avoidance only
  s.velocity_min = Eigen::Vector3d::Constant(-3.0);
  s.velocity_max = Eigen::Vector3d::Constant(3.0);
  return s;
}

TEST(CornerSwap, RobustHardAndSoftReachesWithoutCollisionInBothArchitectures) {
  for (auto arch : {Architecture::kDistributed, Architecture::kDecentralized}) {
    for (unsigned seed = 1; seed <= 5; ++seed) {
      testing::Scenario sc = testing::corner_swap(swap_settings(Formulation::kRobust, arch, ConstraintMode::kBoth), 0.01, seed);
      sc.steps = 300;
      const testing::Outcome o = testing::Loop(sc).run();
      std::printf("robust %-13s seed %u: min distance %.3f, formation error %.4f, goal error %.3f, relaxed %d, fallback %d\n",
                  to_string(arch), seed, o.min_distance, o.final_formation_error, o.final_goal_error, o.relaxed, o.fallback);
      EXPECT_TRUE(o.reached()) << to_string(arch) << " seed " << seed << " error " << o.final_formation_error;
      EXPECT_LT(o.final_goal_error, 0.15) << to_string(arch) << " seed " << seed;
      EXPECT_GE(o.min_distance, 0.5) << to_string(arch) << " seed " << seed;
    }
  }
}

TEST(CornerSwap, PaperFormulationOutcomesAreRecorded) {
  // The paper's Fig. 5 (decentralized): hard only reaches, min 0.54; soft only oscillates
  // forever; both reach, min 0.65. Recorded here (printed), not asserted: see docs/controller.md.
  std::printf("%-13s %-5s %-9s %-9s %-8s %-8s\n", "architecture", "mode", "min dist", "reached", "relaxed", "fallback");
  for (auto arch : {Architecture::kDecentralized, Architecture::kDistributed}) {
    for (auto mode : {ConstraintMode::kHard, ConstraintMode::kSoft, ConstraintMode::kBoth}) {
      testing::Scenario sc = testing::corner_swap(swap_settings(Formulation::kPaper, arch, mode), 0.01, 1);
      sc.steps = 400;
      const testing::Outcome o = testing::Loop(sc).run();
      std::printf("%-13s %-5s %-9.3f %-9s %-8d %-8d\n", to_string(arch), to_string(mode), o.min_distance,
                  o.reached() ? "yes" : "no", o.relaxed, o.fallback);
      EXPECT_TRUE(o.finite);
    }
  }
}

TEST(DiagonalCross, FourQuadcoptersRobustTwentySeedsBothArchitectures) {
  for (auto arch : {Architecture::kDistributed, Architecture::kDecentralized}) {
    int reached = 0;
    double worst = 1e9;
    for (unsigned seed = 1; seed <= 20; ++seed) {
      testing::Scenario sc = testing::diagonal_cross(swap_settings(Formulation::kRobust, arch, ConstraintMode::kBoth), 0.01, seed);
      sc.steps = 400;
      const testing::Outcome o = testing::Loop(sc).run();
      reached += o.reached();
      worst = std::min(worst, o.min_distance);
      EXPECT_TRUE(o.reached()) << to_string(arch) << " seed " << seed << " error " << o.final_formation_error;
      EXPECT_GE(o.min_distance, 0.5) << to_string(arch) << " seed " << seed;
    }
    std::printf("diagonal cross robust %-13s: %d/20 reached, min distance over all runs %.3f\n", to_string(arch), reached, worst);
  }
}

TEST(DiagonalCross, SecondPassIsSupported) {
  testing::Scenario sc = testing::diagonal_cross(swap_settings(Formulation::kRobust, Architecture::kDistributed, ConstraintMode::kBoth), 0.01, 7);
  sc.second_pass = true;
  sc.steps = 400;
  const testing::Outcome o = testing::Loop(sc).run();
  std::printf("diagonal cross robust distributed, second pass: min %.3f, error %.4f\n", o.min_distance, o.final_formation_error);
  EXPECT_TRUE(o.reached());
  EXPECT_GE(o.min_distance, 0.5);
}

}  // namespace
}  // namespace fmpc
