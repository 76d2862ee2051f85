// solve() and solve_prepared() must not touch the heap once the output sizes are set: this test
// counts every global operator new while solving (its own executable, so that the replacement
// operator new sees nothing else).
// The replacement operators pair malloc with free on purpose.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

#include "qp_oracle.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <new>

namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_counting{false};
}  // namespace

void* operator new(std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace fmpc::qp::test {
namespace {

struct Counting {
  Counting() {
    g_allocations = 0;
    g_counting = true;
  }
  ~Counting() { g_counting = false; }
  long count() const { return g_allocations.load(); }
};

TEST(QpSolverNoAlloc, SolveDoesNotAllocate) {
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
