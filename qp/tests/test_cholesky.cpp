// fmpc::qp::dense kernels against Eigen's LLT and triangular solves (the oracle), and against
// their own definitions: L L' = A, L x = b, L' x = b, on random SPD matrices of every size the
// controller uses and beyond, with leading dimensions larger than n, in place, and on matrices
// that are not positive definite. Seeds are printed; set FMPC_TEST_SEED to replay one.
#include "qp_oracle.hpp"

#include <fmpc/qp/cholesky.hpp>

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cstdio>
#include <limits>
#include <random>

namespace fmpc::qp::test {
namespace {

// A random SPD matrix with condition number up to about 1e6 (eigenvalues 1e-3 .. 1e3).
Eigen::MatrixXd random_spd(int n, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), e(-3.0, 3.0);
  const Eigen::MatrixXd M = Eigen::MatrixXd::NullaryExpr(n, n, [&] { return u(rng); });
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(M);
  const Eigen::MatrixXd Q = qr.householderQ();
  Eigen::VectorXd d(n);
  for (int i = 0; i < n; ++i) d(i) = std::pow(10.0, e(rng));
  Eigen::MatrixXd A = Q * d.asDiagonal() * Q.transpose();
  return 0.5 * (A + A.transpose());
}

TEST(DenseCholesky, FactorsAgreeWithEigenAndReproduceTheMatrix) {
  const std::uint64_t seed = test_seed(20261214);
  std::printf("seed %llu (FMPC_TEST_SEED to replay)\n", static_cast<unsigned long long>(seed));
  std::mt19937_64 rng(seed);
  for (int n = 1; n <= 64; ++n) {
    for (int rep = 0; rep < 4; ++rep) {
      const Eigen::MatrixXd A = random_spd(n, rng);
      const int ld = n + rep;  // leading dimension n, n+1, ...
      Eigen::MatrixXd store = Eigen::MatrixXd::Constant(ld, n, 7.0);  // 7: untouched marker
      Eigen::VectorXd inv(n);
      ASSERT_TRUE(dense::cholesky(A.data(), n, store.data(), ld, n, inv.data())) << "n " << n;
      const Eigen::MatrixXd L = store.topRows(n).triangularView<Eigen::Lower>();
      for (int j = 0; j < n; ++j) ASSERT_DOUBLE_EQ(inv(j), 1.0 / L(j, j));
      // The strict upper triangle and the rows beyond n are not touched.
      for (int j = 0; j < n; ++j) {
        for (int i = 0; i < j; ++i) ASSERT_EQ(store(i, j), 7.0);
        for (int i = n; i < ld; ++i) ASSERT_EQ(store(i, j), 7.0);
      }
      const double scale = A.norm();
      EXPECT_LE((L * L.transpose() - A).norm(), 1e-13 * scale) << "n " << n;
      const Eigen::LLT<Eigen::MatrixXd> llt(A);
      const Eigen::MatrixXd Le = llt.matrixL();
      EXPECT_LE((L - Le).norm(), 1e-10 * Le.norm()) << "n " << n;
      // In place.
      Eigen::MatrixXd inplace = A;
      Eigen::VectorXd inv2(n);
      ASSERT_TRUE(dense::cholesky(inplace.data(), n, inplace.data(), n, n, inv2.data()));
      EXPECT_EQ(inv2, inv);
      EXPECT_EQ(Eigen::MatrixXd(inplace.triangularView<Eigen::Lower>()), L);
    }
  }
}

TEST(DenseCholesky, TriangularSolvesAgreeWithEigen) {
  const std::uint64_t seed = test_seed(77);
  std::printf("seed %llu (FMPC_TEST_SEED to replay)\n", static_cast<unsigned long long>(seed));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int n = 1; n <= 40; ++n) {
    const Eigen::MatrixXd A = random_spd(n, rng);
    const int ld = n + 3;
    Eigen::MatrixXd store = Eigen::MatrixXd::Zero(ld, n);
    Eigen::VectorXd invd(n);
    ASSERT_TRUE(dense::cholesky(A.data(), n, store.data(), ld, n, invd.data()));
    const double* inv = invd.data();
    const Eigen::MatrixXd L = store.topRows(n).triangularView<Eigen::Lower>();
    const Eigen::VectorXd b = Eigen::VectorXd::NullaryExpr(n, [&] { return u(rng); });
    Eigen::VectorXd x = b;
    dense::forward(store.data(), ld, inv, n, x.data());
    EXPECT_LE((L * x - b).norm(), 1e-12 * (1.0 + L.norm() * x.norm())) << "forward, n " << n;
    EXPECT_LE((x - L.triangularView<Eigen::Lower>().solve(b)).norm(), 1e-9 * (1.0 + x.norm()));
    Eigen::VectorXd y = b;
    dense::backward(store.data(), ld, inv, n, y.data());
    EXPECT_LE((L.transpose() * y - b).norm(), 1e-12 * (1.0 + L.norm() * y.norm())) << "backward, n " << n;
    // Both: the solution of A z = b.
    Eigen::VectorXd z = b;
    dense::forward(store.data(), ld, inv, n, z.data());
    dense::backward(store.data(), ld, inv, n, z.data());
    EXPECT_LE((A * z - b).norm(), 1e-10 * (1.0 + A.norm() * z.norm())) << "A z = b, n " << n;
    // Several right-hand sides by rows (row stride k + 2) equal the column-wise solves.
    for (int k : {1, 2, 5, 12}) {
      const int ldv = k + 2;
      Eigen::MatrixXd B = Eigen::MatrixXd::NullaryExpr(n, k, [&] { return u(rng); });
      std::vector<double> v(static_cast<size_t>(n) * ldv, -3.0);
      for (int i = 0; i < n; ++i)
        for (int c = 0; c < k; ++c) v[static_cast<size_t>(i) * ldv + c] = B(i, c);
      dense::forward_rows(store.data(), ld, inv, n, v.data(), k, ldv);
      for (int c = 0; c < k; ++c) {
        Eigen::VectorXd col = B.col(c);
        dense::forward(store.data(), ld, inv, n, col.data());
        for (int i = 0; i < n; ++i) ASSERT_NEAR(v[static_cast<size_t>(i) * ldv + c], col(i), 1e-12 * (1.0 + std::abs(col(i))));
      }
      for (int i = 0; i < n; ++i)
        for (int c = k; c < ldv; ++c) ASSERT_EQ(v[static_cast<size_t>(i) * ldv + c], -3.0);  // padding untouched
    }
  }
}

TEST(DenseCholesky, RankUpdateAddsGGTransposeToTheLowerTriangleOnly) {
  const std::uint64_t seed = test_seed(99);
  std::printf("seed %llu (FMPC_TEST_SEED to replay)\n", static_cast<unsigned long long>(seed));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int n = 1; n <= 33; n += 4)
    for (int k = 0; k <= 9; ++k) {
      const int ldg = n + 2, ldh = n + 1;
      const Eigen::MatrixXd G = Eigen::MatrixXd::NullaryExpr(ldg, std::max(k, 1), [&] { return u(rng); });
      const Eigen::MatrixXd H0 = Eigen::MatrixXd::NullaryExpr(ldh, n, [&] { return u(rng); });
      Eigen::MatrixXd H = H0;
      dense::rank_update_lower(G.data(), ldg, n, k, H.data(), ldh);
      const Eigen::MatrixXd want = H0.topRows(n) + G.topLeftCorner(n, k) * G.topLeftCorner(n, k).transpose();
      for (int j = 0; j < n; ++j) {
        for (int i = 0; i < j; ++i) ASSERT_EQ(H(i, j), H0(i, j)) << "upper triangle touched";
        for (int i = j; i < n; ++i) ASSERT_NEAR(H(i, j), want(i, j), 1e-13 * (1.0 + k)) << "n " << n << " k " << k;
        ASSERT_EQ(H(n, j), H0(n, j)) << "row beyond n touched";
      }
    }
}

TEST(DenseCholesky, GramOfRowStoredColumnsIsVTransposeV) {
  const std::uint64_t seed = test_seed(123);
  std::printf("seed %llu (FMPC_TEST_SEED to replay)\n", static_cast<unsigned long long>(seed));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int n = 1; n <= 31; n += 3)
    for (int k = 1; k <= 19; ++k) {
      const int ldv = k + 3, lds = k + 1;
      using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
      const RowMajor V = RowMajor::NullaryExpr(n, ldv, [&] { return u(rng); });
      Eigen::MatrixXd S = Eigen::MatrixXd::Constant(lds, k, 5.0);
      dense::gram_lower_rows(V.data(), ldv, n, k, S.data(), lds);
      const Eigen::MatrixXd want = V.leftCols(k).transpose() * V.leftCols(k);
      for (int c = 0; c < k; ++c) {
        for (int r = 0; r < c; ++r) ASSERT_EQ(S(r, c), 5.0) << "upper triangle touched";
        for (int r = c; r < k; ++r) ASSERT_NEAR(S(r, c), want(r, c), 1e-13 * n) << "n " << n << " k " << k;
        ASSERT_EQ(S(k, c), 5.0) << "row beyond k touched";
      }
    }
}

TEST(DenseCholesky, RejectsMatricesThatAreNotPositiveDefinite) {
  // Indefinite: eigenvalues 1 and -1.
  const double indefinite[4] = {0.0, 1.0, 1.0, 0.0};
  double l[4] = {}, inv[2] = {};
  EXPECT_FALSE(dense::cholesky(indefinite, 2, l, 2, 2, inv));
  // Singular (positive semidefinite).
  const double singular[4] = {1.0, 1.0, 1.0, 1.0};
  EXPECT_FALSE(dense::cholesky(singular, 2, l, 2, 2, inv));
  // NaN on the diagonal, and NaN below it (reaches the second pivot).
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double nan_diag[4] = {nan, 0.0, 0.0, 1.0};
  EXPECT_FALSE(dense::cholesky(nan_diag, 2, l, 2, 2, inv));
  const double nan_off[4] = {1.0, nan, nan, 1.0};
  EXPECT_FALSE(dense::cholesky(nan_off, 2, l, 2, 2, inv));
  // A random SPD matrix made indefinite by one negative eigenvalue, at several sizes.
  std::mt19937_64 rng(test_seed(5));
  for (int n = 2; n <= 30; n += 7) {
    Eigen::MatrixXd A = random_spd(n, rng);
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(A);
    A -= 2.0 * es.eigenvalues()(0) * es.eigenvectors().col(0) * es.eigenvectors().col(0).transpose();
    Eigen::MatrixXd L = Eigen::MatrixXd::Zero(n, n);
    Eigen::VectorXd d(n);
    EXPECT_FALSE(dense::cholesky(A.data(), n, L.data(), n, n, d.data())) << "n " << n;
  }
}

}  // namespace
}  // namespace fmpc::qp::test
