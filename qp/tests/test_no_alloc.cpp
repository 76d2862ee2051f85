// solve() and solve_prepared() must not touch the heap once the output sizes are set: this test
// counts every heap allocation (fmpc::heap_count interposes malloc: Eigen's and operator new's).
#include "qp_oracle.hpp"

#include <fmpc/testing/heap_count.hpp>
#include <gtest/gtest.h>

#include <cstdio>

namespace fmpc::qp::test {
namespace {

struct Counting {
  long start = fmpc::testing::heap_allocations();
  long count() const { return fmpc::testing::heap_allocations() - start; }
};

TEST(QpSolverNoAlloc, SolveDoesNotAllocate) {
  if (!fmpc::testing::heap_allocations_counted()) GTEST_SKIP() << "allocator not interposed (sanitizer build)";
  std::mt19937_64 rng(test_seed(23));
  const int n = 40, m = 120;
  Solver solver(n, 150);
  std::vector<Problem> problems;
  std::vector<KnownProblem> known;
  for (int t = 0; t < 50; ++t) problems.push_back(random_problem(n, m, 1e5, rng));
  for (int t = 0; t < 50; ++t) {
    KnownOptions o;
    o.n = n;
    o.m = m;
    o.active_fraction = 0.5;
    o.bound_active_fraction = 0.3;
    o.degenerate_fraction = 0.2;
    o.parallel_fraction = 0.2;
    known.push_back(known_problem(o, rng));
  }
  // Also infeasible and invalid ones go through the same paths.
  Problem infeasible = problems[0];
  infeasible.A.row(1) = -infeasible.A.row(0);
  infeasible.b(0) = -1.0;
  infeasible.b(1) = -1.0;
  Problem invalid = problems[1];
  invalid.b(3) = std::numeric_limits<double>::quiet_NaN();
  ASSERT_EQ(solve(solver, problems[0]), Status::kOptimal);  // sets the output sizes
  (void)solver.constraint_multipliers();
  int active = 0;
  long allocations = 0;
  {
    Counting c;
    for (const Problem& p : problems) {
      if (solve(solver, p, false) != Status::kOptimal) ADD_FAILURE();
      active += solver.active_count();
      if (solve(solver, p, true) != Status::kOptimal) ADD_FAILURE();
    }
    for (const KnownProblem& kp : known) {
      if (solver.prepare(kp.p.H) != Status::kOptimal) ADD_FAILURE();
      if (solver.solve_prepared(kp.p.f, kp.p.lb, kp.p.ub, kp.p.A, kp.p.b, true) != Status::kOptimal) ADD_FAILURE();
      active += solver.active_count();
      // A guessed working set (set_warm_start): its reduced KKT check and the rounds after it.
      solver.set_warm_start(solver.active_set());
      if (solver.solve_prepared(kp.p.f, kp.p.lb, kp.p.ub, kp.p.A, kp.p.b, true) != Status::kOptimal) ADD_FAILURE();
    }
    // Sizes that change from solve to solve (for example slack variables entering) allocate nothing.
    for (int t = 0; t < 20; ++t) {
      const Problem& p = problems[static_cast<size_t>(t)];
      const int nn = 20 + t, mm = 30 + 3 * t;
      if (solver.solve(p.H.topLeftCorner(nn, nn), p.f.head(nn), p.lb.head(nn), p.ub.head(nn),
                       p.A.topLeftCorner(mm, nn), p.b.head(mm)) == Status::kInvalidInput)
        ADD_FAILURE();
      if (solver.solution().size() != nn || !solver.solution().allFinite()) ADD_FAILURE();
    }
    if (solve(solver, infeasible) != Status::kInfeasible) ADD_FAILURE();
    if (solve(solver, invalid) != Status::kInvalidInput) ADD_FAILURE();
    allocations = c.count();
  }
  std::printf("%d active constraints in total, %ld allocations\n", active, allocations);
  EXPECT_GT(active, 100);
  EXPECT_EQ(allocations, 0);
  // The counter works.
  {
    Counting c;
    auto* p = new std::vector<int>(10);
    delete p;
    EXPECT_GE(c.count(), 1);
  }
}

}  // namespace
}  // namespace fmpc::qp::test
