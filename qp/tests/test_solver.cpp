// Oracle tests of fmpc::qp::Solver: KKT residuals on random QPs, optima known by construction,
// exact brute force on tiny problems, infeasibility certificates, degenerate and parallel
// constraints, the unconstrained case against an LLT solve, warm against cold starts, invalid
// input. Seeds are printed; set FMPC_TEST_SEED to replay one.
#include "qp_oracle.hpp"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cstdio>

namespace fmpc::qp::test {
namespace {

constexpr int kRandomProblems = 10000;

TEST(QpSolver, RandomKktResiduals) {
  std::mt19937_64 rng = seeded_rng(20261213);
  std::uniform_int_distribution<int> nd(1, 60), md(0, 200);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  Solver solver(60, 200);
  int optimal = 0, with_active = 0, many_active = 0;
  double worst = 0.0;
  for (int t = 0; t < kRandomProblems; ++t) {
    const int n = nd(rng);
    const int m = uni(rng) < 0.1 ? 0 : md(rng);
    const double cond = std::pow(10.0, 8.0 * uni(rng));
    const Problem p = random_problem(n, m, cond, rng);
    const Status st = solve(solver, p);
    ASSERT_EQ(st, Status::kOptimal) << "problem " << t << " n " << n << " m " << m << " cond " << cond;
    ++optimal;
    ASSERT_TRUE(solver.x().allFinite());
    const Kkt k = kkt(p, solver);
    worst = std::max(worst, k.max());
    ASSERT_LT(k.max(), 1e-7) << "problem " << t << " n " << n << " m " << m << " cond " << cond
                             << ": stationarity " << k.stationarity << " primal " << k.primal << " dual " << k.dual
                             << " complementarity " << k.complementarity;
    if (solver.active_count() > 0) ++with_active;
    if (solver.active_count() >= std::min(n, 10)) ++many_active;
    const Eigen::VectorXd& x = solver.x();
    EXPECT_NEAR(solver.objective(), p.objective(x), 1e-7 * (1.0 + std::abs(0.5 * x.dot(p.H * x)) + std::abs(p.f.dot(x))));
  }
  std::printf("%d optimal, %d with active constraints, %d with >= min(n,10) active, worst KKT %.3g\n", optimal,
              with_active, many_active, worst);
  EXPECT_GT(with_active, kRandomProblems / 2);
  EXPECT_GT(many_active, kRandomProblems / 10);
}

TEST(QpSolver, KnownOptimumByConstruction) {
  const std::uint64_t seed = test_seed(7);
  std::printf("seed %llu\n", static_cast<unsigned long long>(seed));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::uniform_int_distribution<int> nd(1, 60), md(0, 200);
  Solver solver(60, 200);
  for (int t = 0; t < 2000; ++t) {
    KnownOptions o;
    o.n = nd(rng);
    o.m = md(rng);
    o.cond = std::pow(10.0, 6.0 * uni(rng));
    o.active_fraction = uni(rng);
    o.degenerate_fraction = uni(rng) < 0.3 ? 0.5 * uni(rng) : 0.0;
    o.bound_active_fraction = 0.5 * uni(rng);
    o.parallel_fraction = uni(rng) < 0.3 ? 0.3 * uni(rng) : 0.0;
    o.scale = std::pow(10.0, 4.0 * uni(rng) - 2.0);
    const KnownProblem kp = known_problem(o, rng);
    ASSERT_EQ(solve(solver, kp.p), Status::kOptimal) << "problem " << t;
    const double scale = 1.0 + std::abs(kp.objstar);
    ASSERT_NEAR(solver.objective(), kp.objstar, 1e-8 * scale) << "problem " << t << " n " << o.n << " m " << o.m;
    // x* is unique; its accuracy degrades with the conditioning of H and of the active normals
    // (random square-ish active sets have cond 1e3..1e5); with near-parallel active rows x is
    // not well determined at all, and only the objective is checked.
    if (o.parallel_fraction == 0.0) {
      ASSERT_LT((solver.x() - kp.xstar).lpNorm<Eigen::Infinity>(), 1e-6 * (1.0 + kp.xstar.lpNorm<Eigen::Infinity>()))
          << "problem " << t;
    }
    ASSERT_LT(kkt(kp.p, solver).max(), 1e-7) << "problem " << t;
  }
}

TEST(QpSolver, BruteForceTinyProblems) {
  const std::uint64_t seed = test_seed(11);
  std::printf("seed %llu\n", static_cast<unsigned long long>(seed));
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> nd(1, 4), md(0, 8);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> g;
  Solver solver(4, 8);
  int infeasible = 0, feasible = 0;
  for (int t = 0; t < 1500; ++t) {
    const int n = nd(rng), m = md(rng);
    Problem p;
    p.H = random_spd(n, std::pow(10.0, 3.0 * uni(rng)), 1.0, rng);
    p.f = Eigen::VectorXd::NullaryExpr(n, [&] { return 3.0 * g(rng); });
    p.lb = Eigen::VectorXd::Constant(n, -kInf);
    p.ub = Eigen::VectorXd::Constant(n, kInf);
    // At most 8 finite bounds in total with the rows (brute force over <= 16 constraints).
    for (int i = 0; i < n; ++i) {
      if (uni(rng) < 0.4) p.lb(i) = -uni(rng) * 2.0;
      if (uni(rng) < 0.4) p.ub(i) = uni(rng) * 2.0;
    }
    p.A = Eigen::MatrixXd::NullaryExpr(m, n, [&] { return g(rng); });
    // Random offsets: some problems are infeasible.
    p.b = Eigen::VectorXd::NullaryExpr(m, [&] { return g(rng) - 0.3; });
    if (m >= 2 && uni(rng) < 0.2) p.A.row(1) = p.A.row(0);  // duplicated row
    Eigen::VectorXd xb;
    double ob = 0;
    const bool feas = brute_force(p, xb, ob);
    const Status st = solve(solver, p);
    if (!feas) {
      ++infeasible;
      EXPECT_EQ(st, Status::kInfeasible) << "problem " << t;
      continue;
    }
    ++feasible;
    ASSERT_EQ(st, Status::kOptimal) << "problem " << t;
    EXPECT_NEAR(solver.objective(), ob, 1e-7 * (1.0 + std::abs(ob))) << "problem " << t;
    EXPECT_LT((solver.x() - xb).lpNorm<Eigen::Infinity>(), 1e-6 * (1.0 + xb.lpNorm<Eigen::Infinity>())) << "problem " << t;
  }
  std::printf("%d feasible, %d infeasible\n", feasible, infeasible);
  EXPECT_GT(infeasible, 50);
  EXPECT_GT(feasible, 500);
}

TEST(QpSolver, UnconstrainedEqualsLlt) {
  std::mt19937_64 rng(test_seed(3));
  Solver solver(40, 10);
  for (int t = 0; t < 200; ++t) {
    const int n = 1 + t % 40;
    Problem p;
    p.H = random_spd(n, 1e4, 2.0, rng);
    p.f = Eigen::VectorXd::Random(n);
    p.lb = Eigen::VectorXd::Constant(n, -kInf);
    p.ub = Eigen::VectorXd::Constant(n, kInf);
    const Eigen::VectorXd xu = p.H.llt().solve(-p.f);
    // Constraints that are inactive at the unconstrained optimum.
    p.A = Eigen::MatrixXd::Random(5, n);
    p.b = p.A * xu + Eigen::VectorXd::Constant(5, 0.1);
    if (t % 2) {
      p.lb = xu.array() - 1.0;
      p.ub = xu.array() + 1.0;
    }
    ASSERT_EQ(solve(solver, p), Status::kOptimal);
    EXPECT_EQ(solver.active_count(), 0);
    EXPECT_EQ(solver.iterations(), 0);
    EXPECT_TRUE(solver.x() == solver.solution());
    EXPECT_LT((solver.x() - xu).norm(), 1e-10 * (1.0 + xu.norm()) * 1e4);
  }
}

TEST(QpSolver, InfeasibleDetected) {
  std::mt19937_64 rng(test_seed(5));
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  Solver solver(30, 40);
  for (int t = 0; t < 300; ++t) {
    const int n = 1 + t % 30;
    Problem p;
    p.H = random_spd(n, 1e3, 1.0, rng);
    p.f = Eigen::VectorXd::NullaryExpr(n, [&] { return g(rng); });
    p.lb = Eigen::VectorXd::Constant(n, -kInf);
    p.ub = Eigen::VectorXd::Constant(n, kInf);
    const int kind = t % 3;
    if (kind == 0) {  // a'x <= -1 and -a'x <= -1, among random feasible rows
      const int m = 2 + t % 10;
      p.A = Eigen::MatrixXd::NullaryExpr(m, n, [&] { return g(rng); });
      p.b = Eigen::VectorXd::Constant(m, 10.0);
      p.A.row(m - 1) = -p.A.row(0);
      p.b(0) = -1.0;
      p.b(m - 1) = -1.0;
    } else if (kind == 1) {  // Farkas: a_k = -sum w_j a_j, b_k < -sum w_j b_j
      const int k = 1 + t % std::min(n + 2, 8);
      p.A.resize(k + 1, n);
      p.b.resize(k + 1);
      Eigen::VectorXd w(k);
      p.A.row(k).setZero();
      double wb = 0.0;
      for (int j = 0; j < k; ++j) {
        p.A.row(j) = Eigen::RowVectorXd::NullaryExpr(n, [&] { return g(rng); });
        p.b(j) = g(rng);
        w(j) = 0.1 + uni(rng);
        p.A.row(k) -= w(j) * p.A.row(j);
        wb += w(j) * p.b(j);
      }
      p.b(k) = -wb - 0.5;
    } else {  // box [0,1]^n and sum x >= n + 0.5
      p.lb.setZero();
      p.ub.setOnes();
      p.A = -Eigen::MatrixXd::Ones(1, n);
      p.b = Eigen::VectorXd::Constant(1, -(n + 0.5));
    }
    const Status st = solve(solver, p);
    EXPECT_EQ(st, Status::kInfeasible) << "problem " << t << " kind " << kind;
    EXPECT_TRUE(solver.x().allFinite());
  }
}

TEST(QpSolver, DuplicatedParallelAndDegenerate) {
  std::mt19937_64 rng(test_seed(9));
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  Solver solver(20, 120);
  for (int t = 0; t < 300; ++t) {
    KnownOptions o;
    o.n = 2 + t % 19;
    o.m = 20 + t % 100;
    o.cond = 1e3;
    o.active_fraction = 0.8;
    o.degenerate_fraction = 0.6;  // many zero multipliers and zero slacks: degenerate vertices
    o.parallel_fraction = 0.5;    // exact and near-parallel copies
    o.bound_active_fraction = 0.3;
    KnownProblem kp = known_problem(o, rng);
    // Exact duplicates of every third row as well.
    const int m = kp.p.m();
    for (int j = 2; j < m; j += 3) {
      kp.p.A.row(j) = kp.p.A.row(j - 2);
      kp.p.b(j) = kp.p.b(j - 2);
    }
    kp.objstar = kp.p.objective(kp.xstar);
    // The duplicated rows keep x* feasible, and the KKT point is unchanged (zero multipliers on
    // the copies): only check x* stays a KKT point of the modified problem via the solver.
    ASSERT_EQ(solve(solver, kp.p), Status::kOptimal) << "problem " << t;
    const Kkt k = kkt(kp.p, solver);
    ASSERT_LT(k.max(), 1e-8) << "problem " << t;
  }
  // A vertex of the unit box where 2n constraints meet (n rows x_i <= 0 duplicated, bounds).
  {
    const int n = 6;
    Problem p;
    p.H = Eigen::MatrixXd::Identity(n, n);
    p.f = -Eigen::VectorXd::Ones(n);
    p.lb = Eigen::VectorXd::Constant(n, -1.0);
    p.ub = Eigen::VectorXd::Zero(n);
    p.A.resize(3 * n, n);
    p.A << Eigen::MatrixXd::Identity(n, n), 2.0 * Eigen::MatrixXd::Identity(n, n), Eigen::MatrixXd::Ones(n, n);
    p.b = Eigen::VectorXd::Zero(3 * n);
    ASSERT_EQ(solve(solver, p), Status::kOptimal);
    EXPECT_LT(solver.x().norm(), 1e-12);
    EXPECT_LT(kkt(p, solver).max(), 1e-12);
  }
}

TEST(QpSolver, WarmStartMatchesCold) {
  std::mt19937_64 rng(test_seed(13));
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  Solver cold(40, 100), warm(40, 100);
  int fewer = 0, total_cold = 0, total_warm = 0;
  for (int seq = 0; seq < 40; ++seq) {
    const int n = 5 + seq % 36, m = 20 + seq % 80;
    Problem p = random_problem(n, m, std::pow(10.0, 4 * uni(rng)), rng);
    const Eigen::VectorXd f0 = p.f;
    for (int step = 0; step < 20; ++step) {
      // A sequence of neighbouring problems, as in MPC.
      p.f = f0 + 0.02 * step * Eigen::VectorXd::NullaryExpr(n, [&] { return g(rng); }).cwiseProduct(p.H.diagonal());
      ASSERT_EQ(solve(cold, p, false), Status::kOptimal);
      ASSERT_EQ(solve(warm, p, true), Status::kOptimal);
      EXPECT_LT((cold.x() - warm.x()).lpNorm<Eigen::Infinity>(), 1e-7 * (1.0 + cold.x().lpNorm<Eigen::Infinity>()));
      EXPECT_NEAR(cold.objective(), warm.objective(), 1e-9 * (1.0 + std::abs(cold.objective())));
      EXPECT_LT(kkt(p, warm).max(), 1e-8);
      total_cold += cold.iterations();
      total_warm += warm.iterations();
      if (warm.iterations() < cold.iterations()) ++fewer;
    }
  }
  std::printf("iterations: cold %d, warm %d; warm fewer in %d of 800\n", total_cold, total_warm, fewer);
  EXPECT_LT(total_warm, total_cold);
  // An explicit working set (for example a shifted one) also gives the cold solution.
  Problem p = random_problem(10, 30, 10.0, rng);
  ASSERT_EQ(solve(cold, p), Status::kOptimal);
  std::vector<ActiveConstraint> guess = {{ActiveConstraint::Kind::kRow, 0}, {ActiveConstraint::Kind::kRow, 3},
                                         {ActiveConstraint::Kind::kLower, 2}, {ActiveConstraint::Kind::kRow, 99}};
  warm.set_warm_start(guess);
  ASSERT_EQ(solve(warm, p, true), Status::kOptimal);
  EXPECT_LT((cold.x() - warm.x()).norm(), 1e-8 * (1.0 + cold.x().norm()));
}

TEST(QpSolver, WarmSolveKeepsTheFactorOfAnUnchangedHessian) {
  // A warm solve(H) with H bit for bit the previous one keeps the factor and its inverse. Oracle:
  // a second solver on the same sequence made to factor every time (prepare() of another matrix
  // in between drops what it holds, the working set stays): the same bits and iteration counts.
  // A changed H (its diagonal raised) must be factored again: the same bits as the oracle too.
  std::mt19937_64 rng(test_seed(17));
  std::normal_distribution<double> g;
  Solver held(30, 60), fresh(30, 60);
  const Eigen::MatrixXd other = Eigen::MatrixXd::Identity(2, 2);
  for (int seq = 0; seq < 10; ++seq) {
    const int n = 6 + 2 * seq, m = 10 + 5 * seq;
    Problem p = random_problem(n, m, 100.0, rng);
    const Eigen::VectorXd f0 = p.f;
    for (int step = 0; step < 12; ++step) {
      if (step == 8) p.H.diagonal().array() += 0.5;
      p.f = f0 + 0.05 * step * Eigen::VectorXd::NullaryExpr(n, [&] { return g(rng); });
      ASSERT_EQ(fresh.prepare(other), Status::kOptimal);
      const Status sf = solve(fresh, p, true), sh = solve(held, p, true);
      ASSERT_EQ(sh, sf) << "sequence " << seq << " step " << step;
      ASSERT_EQ(sh, Status::kOptimal);
      EXPECT_EQ(held.iterations(), fresh.iterations()) << "sequence " << seq << " step " << step;
      for (int i = 0; i < n; ++i) ASSERT_EQ(held.x()(i), fresh.x()(i)) << "sequence " << seq << " step " << step;
      EXPECT_LT(kkt(p, held).max(), 1e-8);
    }
  }
}

TEST(QpSolver, GuessedWorkingSetIsCheckedAsAWhole) {
  // set_warm_start(S) then a warm solve: S is first checked as a whole (reduced KKT system with
  // the bound variables eliminated, then primal-dual rounds). The oracle is the cold solve: same
  // x whatever the guess. The exact active set is accepted at once (no dual iteration: at most
  // the changes the rounds made); a neighbouring problem's set, random subsets and supersets
  // (dependent rows) give the cold solution too.
  std::mt19937_64 rng(test_seed(19));
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> g;
  Solver cold(40, 120), warm(40, 120);
  int exact_at_once = 0, tried = 0;
  for (int t = 0; t < 300; ++t) {
    const int n = 2 + t % 39, m = 5 + (7 * t) % 110;
    Problem p;
    if (t % 2 == 0) {
      p = random_problem(n, m, std::pow(10.0, 5 * uni(rng)), rng);
    } else {
      KnownOptions o;
      o.n = n;
      o.m = m;
      o.active_fraction = 0.6;
      o.bound_active_fraction = 0.4;
      o.degenerate_fraction = 0.2;
      o.parallel_fraction = 0.1;
      p = known_problem(o, rng).p;
    }
    ASSERT_EQ(solve(cold, p), Status::kOptimal) << t;
    const std::vector<ActiveConstraint> exact(cold.active_set().begin(), cold.active_set().end());
    const double scale = 1.0 + cold.x().lpNorm<Eigen::Infinity>();
    // 1. The exact set.
    warm.set_warm_start(exact);
    ASSERT_EQ(solve(warm, p, true), Status::kOptimal) << t;
    EXPECT_LT((warm.x() - cold.x()).lpNorm<Eigen::Infinity>(), 1e-8 * scale) << t;
    EXPECT_LT(kkt(p, warm).max(), 1e-8) << t;
    ++tried;
    exact_at_once += warm.iterations() == 0;
    // 2. Random subsets and supersets of it (extra rows, opposite bounds).
    for (int k = 0; k < 3; ++k) {
      std::vector<ActiveConstraint> guess;
      for (const auto& c : exact)
        if (uni(rng) < 0.7) guess.push_back(c);
      for (int e = 0; e < 3; ++e) {
        if (uni(rng) < 0.5) guess.push_back({ActiveConstraint::Kind::kRow, static_cast<int>(uni(rng) * m)});
        else guess.push_back({uni(rng) < 0.5 ? ActiveConstraint::Kind::kLower : ActiveConstraint::Kind::kUpper,
                              static_cast<int>(uni(rng) * n)});
      }
      warm.set_warm_start(guess);
      ASSERT_EQ(solve(warm, p, true), Status::kOptimal) << t;
      EXPECT_LT((warm.x() - cold.x()).lpNorm<Eigen::Infinity>(), 1e-8 * scale) << t << " guess " << k;
    }
    // 3. The set of this problem for a neighbouring one (as from the previous MPC step).
    Problem q = p;
    q.f += 0.05 * Eigen::VectorXd::NullaryExpr(n, [&] { return g(rng); }).cwiseProduct(p.H.diagonal());
    ASSERT_EQ(solve(cold, q), Status::kOptimal) << t;
    warm.set_warm_start(exact);
    ASSERT_EQ(solve(warm, q, true), Status::kOptimal) << t;
    EXPECT_LT((warm.x() - cold.x()).lpNorm<Eigen::Infinity>(), 1e-8 * (1.0 + cold.x().lpNorm<Eigen::Infinity>())) << t;
    EXPECT_LT(kkt(q, warm).max(), 1e-8) << t;
  }
  std::printf("exact working set accepted at once in %d of %d problems\n", exact_at_once, tried);
  EXPECT_GT(exact_at_once, tried * 8 / 10);
}

TEST(QpSolver, PreparedFactorMatchesPlainSolve) {
  std::mt19937_64 rng(test_seed(17));
  Solver a(30, 60), b(30, 60), c(30, 60);
  for (int t = 0; t < 100; ++t) {
    const Problem p = random_problem(30, 60, 1e3, rng);
    ASSERT_EQ(solve(a, p), Status::kOptimal);
    ASSERT_EQ(b.prepare(p.H), Status::kOptimal);
    ASSERT_EQ(b.solve_prepared(p.f, p.lb, p.ub, p.A, p.b), Status::kOptimal);
    const Eigen::MatrixXd L = p.H.llt().matrixL();
    ASSERT_EQ(c.prepare_factor(L), Status::kOptimal);
    ASSERT_EQ(c.solve_prepared(p.f, p.lb, p.ub, p.A, p.b), Status::kOptimal);
    EXPECT_LT((a.x() - b.x()).norm(), 1e-12 * (1.0 + a.x().norm()));
    EXPECT_LT((a.x() - c.x()).norm(), 1e-9 * (1.0 + a.x().norm()));
    EXPECT_NEAR(a.objective(), c.objective(), 1e-9 * (1.0 + std::abs(a.objective())));
  }
}

TEST(QpSolver, RepreparedSameFactorGivesBitwiseTheSameSolutions) {
  // The MPC hands the same factor step after step (constant Hessian); the solver then keeps the
  // inverse factor it formed (no second O(n^3) inversion). Oracle: a fresh solver given the same
  // factor and problem, bit for bit; and after a different factor, again bit for bit (a stale
  // inverse would give another solution).
  std::mt19937_64 rng(test_seed(23));
  Solver reused(20, 40);
  int constrained = 0;
  for (int t = 0; t < 60; ++t) {
    // Three problems per Hessian, then a new Hessian; constraints active in most of them.
    const Problem p = random_problem(20, 40, 1e3, rng);
    const Eigen::MatrixXd L = p.H.llt().matrixL();
    for (int k = 0; k < 3; ++k) {
      Problem q = p;
      q.f = p.f * (1.0 + 0.5 * k);
      ASSERT_EQ(reused.prepare_factor(L), Status::kOptimal);
      const Status a = reused.solve_prepared(q.f, q.lb, q.ub, q.A, q.b);
      Solver fresh(20, 40);
      ASSERT_EQ(fresh.prepare_factor(L), Status::kOptimal);
      const Status b = fresh.solve_prepared(q.f, q.lb, q.ub, q.A, q.b);
      ASSERT_EQ(a, b) << t << " " << k;
      EXPECT_EQ(reused.iterations(), fresh.iterations()) << t << " " << k;
      for (int i = 0; i < 20; ++i) ASSERT_EQ(reused.x()(i), fresh.x()(i)) << t << " " << k << " " << i;
      constrained += fresh.iterations() > 0;
    }
  }
  std::printf("constrained solves: %d of 180\n", constrained);
  EXPECT_GT(constrained, 120) << "most solves must add constraints (the inverse factor is used)";
}

TEST(QpSolver, InvalidInputAndNonConvex) {
  Solver s(4, 3);
  const Eigen::MatrixXd H = Eigen::MatrixXd::Identity(3, 3);
  const Eigen::VectorXd f = Eigen::VectorXd::Ones(3);
  const Eigen::VectorXd lb = Eigen::VectorXd::Constant(3, -1.0), ub = Eigen::VectorXd::Constant(3, 1.0);
  const Eigen::MatrixXd A = Eigen::MatrixXd::Ones(2, 3);
  const Eigen::VectorXd b = Eigen::VectorXd::Ones(2);
  ASSERT_EQ(s.solve(H, f, lb, ub, A, b), Status::kOptimal);
  auto expect_status = [&](Status want, const Eigen::MatrixXd& h, const Eigen::VectorXd& ff, const Eigen::VectorXd& l,
                           const Eigen::VectorXd& u, const Eigen::MatrixXd& a, const Eigen::VectorXd& bb, const char* what) {
    EXPECT_EQ(s.solve(h, ff, l, u, a, bb), want) << what;
    EXPECT_TRUE(s.x().allFinite()) << what;
    EXPECT_TRUE(s.bound_multipliers().allFinite()) << what;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Eigen::MatrixXd Hbad = H;
  Hbad(1, 1) = nan;
  expect_status(Status::kInvalidInput, Hbad, f, lb, ub, A, b, "NaN in H");
  Hbad = H;
  Hbad(0, 2) = kInf;
  expect_status(Status::kInvalidInput, Hbad, f, lb, ub, A, b, "inf in H");
  Hbad = H;
  Hbad(0, 1) = 0.5;
  expect_status(Status::kInvalidInput, Hbad, f, lb, ub, A, b, "asymmetric H");
  Eigen::VectorXd v = f;
  v(2) = nan;
  expect_status(Status::kInvalidInput, H, v, lb, ub, A, b, "NaN in f");
  v = f;
  v(0) = -kInf;
  expect_status(Status::kInvalidInput, H, v, lb, ub, A, b, "inf in f");
  Eigen::MatrixXd Abad = A;
  Abad(1, 2) = nan;
  expect_status(Status::kInvalidInput, H, f, lb, ub, Abad, b, "NaN in A");
  Abad(1, 2) = kInf;
  expect_status(Status::kInvalidInput, H, f, lb, ub, Abad, b, "inf in A");
  v = b;
  v(0) = kInf;
  expect_status(Status::kInvalidInput, H, f, lb, ub, A, v, "inf in b");
  v = lb;
  v(1) = nan;
  expect_status(Status::kInvalidInput, H, f, v, ub, A, b, "NaN in lb");
  v = ub;
  v(1) = nan;
  expect_status(Status::kInvalidInput, H, f, lb, v, A, b, "NaN in ub");
  v = lb;
  v(1) = 2.0;
  expect_status(Status::kInvalidInput, H, f, v, ub, A, b, "lb > ub");
  v = lb;
  v(0) = kInf;
  expect_status(Status::kInvalidInput, H, f, v, Eigen::VectorXd::Constant(3, kInf), A, b, "lb = +inf");
  expect_status(Status::kInvalidInput, Eigen::MatrixXd::Identity(5, 5), Eigen::VectorXd::Ones(5),
                Eigen::VectorXd::Zero(5), Eigen::VectorXd::Ones(5), Eigen::MatrixXd::Zero(0, 5), Eigen::VectorXd::Zero(0),
                "n beyond workspace");
  expect_status(Status::kInvalidInput, H, f, lb, ub, Eigen::MatrixXd::Ones(4, 3), Eigen::VectorXd::Ones(4),
                "m beyond workspace");
  expect_status(Status::kInvalidInput, H, f, lb, ub, Eigen::MatrixXd::Ones(2, 2), b, "A columns");
  expect_status(Status::kInvalidInput, H, Eigen::VectorXd::Ones(2), lb, ub, A, b, "f size");
  // Non-convex: indefinite, singular, negative definite, and a tiny pivot.
  Eigen::MatrixXd Hn = H;
  Hn(2, 2) = -1.0;
  expect_status(Status::kNonConvex, Hn, f, lb, ub, A, b, "indefinite H");
  Hn(2, 2) = 0.0;
  expect_status(Status::kNonConvex, Hn, f, lb, ub, A, b, "singular H");
  expect_status(Status::kNonConvex, -H, f, lb, ub, A, b, "negative definite H");
  Hn = Eigen::MatrixXd::Ones(3, 3);
  Hn.diagonal().array() += 1e-15;
  expect_status(Status::kNonConvex, Hn, f, lb, ub, A, b, "nearly singular H");
  // lb == ub is valid (a fixed variable).
  v = lb;
  v(1) = ub(1);
  EXPECT_EQ(s.solve(H, f, v, ub, A, b), Status::kOptimal);
  EXPECT_NEAR(s.x()(1), 1.0, 1e-12);
  // Nothing prepared.
  Solver fresh(3, 2);
  EXPECT_EQ(fresh.solve_prepared(f, lb, ub, A, b), Status::kInvalidInput);
  EXPECT_THROW(Solver(0, 1), std::invalid_argument);
  EXPECT_THROW(Solver(3, -1), std::invalid_argument);
  Settings bad;
  bad.tolerance = -1.0;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
  bad = {};
  bad.max_iterations = -3;
  EXPECT_THROW(Solver(3, 1, bad), std::invalid_argument);
}

TEST(QpSolver, IterationLimitKeepsFiniteIterate) {
  std::mt19937_64 rng(test_seed(19));
  Settings st;
  st.max_iterations = 2;
  Solver s(30, 100, st);
  int limited = 0;
  for (int t = 0; t < 50; ++t) {
    const Problem p = random_problem(30, 100, 1e4, rng);
    const Status status = solve(s, p);
    EXPECT_TRUE(status == Status::kOptimal || status == Status::kIterationLimit);
    EXPECT_TRUE(s.x().allFinite());
    if (status == Status::kIterationLimit) {
      ++limited;
      EXPECT_EQ(s.iterations(), 2);
    }
  }
  EXPECT_GT(limited, 10);
}

TEST(QpSolver, StatusNames) {
  EXPECT_STREQ(to_string(Status::kOptimal), "optimal");
  EXPECT_STREQ(to_string(Status::kInfeasible), "infeasible");
  EXPECT_STREQ(to_string(Status::kIterationLimit), "iteration_limit");
  EXPECT_STREQ(to_string(Status::kNonConvex), "non_convex");
  EXPECT_STREQ(to_string(Status::kInvalidInput), "invalid_input");
}

}  // namespace
}  // namespace fmpc::qp::test
