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
#include <vector>

namespace fmpc::qp::test {
namespace {

// Random SPD matrices: condition number 1e6, eigenvalues 1e-3 .. 1e3 (qp_oracle.hpp).
constexpr double kCond = 1e6, kScale = 1e-3;

TEST(DenseCholesky, FactorsAgreeWithEigenAndReproduceTheMatrix) {
  std::mt19937_64 rng = seeded_rng(20261214);
  for (int n = 1; n <= 64; ++n) {
    for (int rep = 0; rep < 4; ++rep) {
      const Eigen::MatrixXd A = random_spd(n, kCond, kScale, rng);
      // Only the lower triangle may be read (the controller's H has a stale upper one): NaN above.
      Eigen::MatrixXd Alow = A;
      Alow.triangularView<Eigen::StrictlyUpper>().setConstant(std::numeric_limits<double>::quiet_NaN());
      const int ld = n + rep;  // leading dimension n, n+1, ...
      Eigen::MatrixXd store = Eigen::MatrixXd::Constant(ld, n, 7.0);  // 7: untouched marker
      Eigen::VectorXd inv(n);
      ASSERT_TRUE(dense::cholesky(Alow.data(), n, store.data(), ld, n, inv.data())) << "n " << n;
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
      // In place, with the same leading dimension ld > n (as the controller factors S in place).
      Eigen::MatrixXd inplace = Eigen::MatrixXd::Constant(ld, n, 7.0);
      inplace.topRows(n) = Alow;
      Eigen::VectorXd inv2(n);
      ASSERT_TRUE(dense::cholesky(inplace.data(), ld, inplace.data(), ld, n, inv2.data()));
      EXPECT_EQ(Eigen::MatrixXd(inplace.topRows(n).triangularView<Eigen::Lower>()), L);
      EXPECT_EQ(inv2, inv);
    }
  }
}

TEST(DenseCholesky, TriangularSolvesAgreeWithEigen) {
  std::mt19937_64 rng = seeded_rng(77);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int n = 1; n <= 40; ++n) {
    const Eigen::MatrixXd A = random_spd(n, kCond, kScale, rng);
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
    for (int k = 1; k <= 20; ++k) {  // every mix of the 8-, 4-, 2- and 1-wide blocks up to two 8s
      const int ldv = k + 2;
      Eigen::MatrixXd B = Eigen::MatrixXd::NullaryExpr(n, k, [&] { return u(rng); });
      std::vector<double> v(static_cast<size_t>(n) * ldv, -3.0);
      for (int i = 0; i < n; ++i)
        for (int c = 0; c < k; ++c) v[static_cast<size_t>(i) * ldv + c] = B(i, c);
      dense::forward_rows(store.data(), ld, inv, n, v.data(), k, ldv);
      for (int c = 0; c < k; ++c) {
        Eigen::VectorXd col = B.col(c);
        dense::forward(store.data(), ld, inv, n, col.data());
        // Bit for bit (same operations in the same order): kept columns equal recomputed ones.
        for (int i = 0; i < n; ++i) ASSERT_EQ(v[static_cast<size_t>(i) * ldv + c], col(i)) << "n " << n << " k " << k;
      }
      for (int i = 0; i < n; ++i)
        for (int c = k; c < ldv; ++c) ASSERT_EQ(v[static_cast<size_t>(i) * ldv + c], -3.0);  // padding untouched
    }
  }
}

TEST(DenseCholesky, RankUpdateAddsGGTransposeToTheLowerTriangleOnly) {
  std::mt19937_64 rng = seeded_rng(99);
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
  std::mt19937_64 rng = seeded_rng(123);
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

TEST(DenseCholesky, PrefixResumesAfterADroppedDependentColumn) {
  // The controller's use: factor a Gram matrix in place; at the first column whose pivot is not
  // above 1e-12 of its diagonal, delete that row and column and resume at that column. The result
  // must be the factor of the Gram matrix of the remaining columns, computed from scratch.
  std::mt19937_64 rng = seeded_rng(31);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const int rows = 12, k = 9, ld = 11;
    Eigen::MatrixXd V = Eigen::MatrixXd::NullaryExpr(rows, k, [&] { return u(rng); });
    // Columns 3 and 6 depend on earlier ones (sums of two), column 8 repeats column 0.
    V.col(3) = V.col(1) - 0.5 * V.col(2);
    V.col(6) = 2.0 * V.col(0) + V.col(4);
    V.col(8) = V.col(0);
    const Eigen::MatrixXd S = V.transpose() * V;
    Eigen::MatrixXd F = Eigen::MatrixXd::Zero(ld, ld);
    F.topLeftCorner(k, k) = S;
    std::vector<int> members(k);
    for (int j = 0; j < k; ++j) members[j] = j;
    Eigen::VectorXd inv(k);
    int nw = k, first = 0;
    while (true) {
      const int bad = dense::cholesky_prefix(F.data(), ld, F.data(), ld, nw, inv.data(), first, 1e-12);
      if (bad == nw) break;
      dense::remove_row_column_lower(F.data(), ld, nw, bad);
      members.erase(members.begin() + bad);
      --nw;
      first = bad;
    }
    ASSERT_EQ(members, (std::vector<int>{0, 1, 2, 4, 5, 7})) << "trial " << trial;
    Eigen::MatrixXd W(rows, nw);
    for (int j = 0; j < nw; ++j) W.col(j) = V.col(members[j]);
    const Eigen::MatrixXd Sw = W.transpose() * W;
    const Eigen::MatrixXd Lw = Sw.llt().matrixL();
    const Eigen::MatrixXd L = F.topLeftCorner(nw, nw).triangularView<Eigen::Lower>();
    EXPECT_LE((L - Lw).norm(), 1e-10 * Lw.norm()) << "trial " << trial;
    for (int j = 0; j < nw; ++j) EXPECT_DOUBLE_EQ(inv(j), 1.0 / L(j, j));
  }
}

TEST(DenseCholesky, RemoveRowColumnLowerShiftsTheLowerTriangleOnly) {
  // Entry (i, j) of a 6 x 6 lower triangle holds 10 i + j; NaN above (never read or written).
  const int n = 6, ld = 7;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int k = 0; k < n; ++k) {
    Eigen::MatrixXd M = Eigen::MatrixXd::Constant(ld, n, nan);
    for (int j = 0; j < n; ++j)
      for (int i = j; i < n; ++i) M(i, j) = 10.0 * i + j;
    dense::remove_row_column_lower(M.data(), ld, n, k);
    auto old = [&](int i) { return i < k ? i : i + 1; };  // new index -> old index
    for (int j = 0; j + 1 < n; ++j) {
      for (int i = j; i + 1 < n; ++i) ASSERT_EQ(M(i, j), 10.0 * old(i) + old(j)) << "k " << k;
      for (int i = 0; i < j; ++i) ASSERT_TRUE(std::isnan(M(i, j))) << "upper triangle written, k " << k;
    }
  }
  // Two dependent columns in a row at the same position, and a zero column first: the resumed
  // factorisation drops each in turn (down to nothing for a single zero column).
  std::mt19937_64 rng = seeded_rng(41);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::MatrixXd V = Eigen::MatrixXd::NullaryExpr(8, 6, [&] { return u(rng); });
  V.col(0).setZero();
  V.col(3) = V.col(1) + V.col(2);
  V.col(4) = V.col(1) - V.col(2);
  Eigen::MatrixXd F = V.transpose() * V;
  Eigen::VectorXd inv(6);
  int nw = 6, first = 0;
  std::vector<int> left = {0, 1, 2, 3, 4, 5}, dropped;
  while (nw > 0) {
    const int bad = dense::cholesky_prefix(F.data(), 6, F.data(), 6, nw, inv.data(), first, 1e-12);
    if (bad == nw) break;
    dense::remove_row_column_lower(F.data(), 6, nw, bad);
    dropped.push_back(left[bad]);
    left.erase(left.begin() + bad);
    --nw;
    first = bad;
  }
  EXPECT_EQ(dropped, (std::vector<int>{0, 3, 4}));
  Eigen::MatrixXd W(8, nw);
  for (int j = 0; j < nw; ++j) W.col(j) = V.col(left[j]);
  const Eigen::MatrixXd Lw = Eigen::MatrixXd(W.transpose() * W).llt().matrixL();
  EXPECT_LE((Eigen::MatrixXd(F.topLeftCorner(nw, nw).triangularView<Eigen::Lower>()) - Lw).norm(), 1e-10 * Lw.norm());
  double zero = 0.0, l0 = 0.0, i0 = 0.0;
  EXPECT_EQ(dense::cholesky_prefix(&zero, 1, &l0, 1, 1, &i0, 0, 1e-12), 0);
}

// The solver's products (qp::Solver on qp::dense): y = A x and y = A' x sum in index order, so
// each entry is bit for bit the plain loop's; against Eigen's products to rounding; rank-one
// update A - u v' entry by entry exact. Leading dimensions beyond the rows, rows beyond untouched.
TEST(DenseCholesky, ProductsAndRankOneUpdateAreTheirDefinitions) {
  std::mt19937_64 rng = seeded_rng(61);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int rows = 1; rows <= 41; rows += 4)
    for (int cols = 0; cols <= 23; ++cols) {
      const int lda = rows + 2;
      const Eigen::MatrixXd A = Eigen::MatrixXd::NullaryExpr(lda, std::max(cols, 1), [&] { return u(rng); });
      const Eigen::VectorXd x = Eigen::VectorXd::NullaryExpr(std::max(cols, 1), [&] { return u(rng); });
      const Eigen::VectorXd xr = Eigen::VectorXd::NullaryExpr(rows, [&] { return u(rng); });
      // y = M v with M = A (transposed: A'), each entry the sum over k in index order.
      auto check = [&](bool transposed, const Eigen::VectorXd& v, int out, int len) {
        Eigen::VectorXd y = Eigen::VectorXd::Constant(out + 1, 9.0);
        if (transposed) dense::multiply_transposed(A.data(), lda, rows, cols, v.data(), y.data());
        else dense::multiply(A.data(), lda, rows, cols, v.data(), y.data());
        for (int e = 0; e < out; ++e) {
          double want = 0.0;
          for (int k = 0; k < len; ++k) want += (transposed ? A(k, e) : A(e, k)) * v(k);
          ASSERT_EQ(y(e), want) << "rows " << rows << " cols " << cols << " entry " << e << " transposed " << transposed;
        }
        ASSERT_EQ(y(out), 9.0) << "entry beyond the result touched";
        if (len > 0 && out > 0) {
          const Eigen::VectorXd ref = transposed ? Eigen::VectorXd(A.topLeftCorner(rows, cols).transpose() * v.head(rows))
                                                 : Eigen::VectorXd(A.topLeftCorner(rows, cols) * v.head(cols));
          ASSERT_LE((y.head(out) - ref).lpNorm<Eigen::Infinity>(), 1e-14 * len);
        }
      };
      check(false, x, rows, cols);
      check(true, xr, cols, rows);
      Eigen::MatrixXd B = A;
      dense::rank_one_sub(B.data(), lda, rows, cols, xr.data(), x.data());
      for (int c = 0; c < cols; ++c)
        for (int i = 0; i < lda; ++i) ASSERT_EQ(B(i, c), i < rows ? A(i, c) - xr(i) * x(c) : A(i, c));
    }
}

TEST(DenseCholesky, TriangularProductsAreTheirDefinitions) {
  // y = L x and y = L' x with L lower triangular: bit for bit the sums in index order, the strict
  // upper triangle (NaN here) never read, nothing beyond y written.
  std::mt19937_64 rng = seeded_rng(67);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int n = 1; n <= 40; ++n) {
    const int ldl = n + 3;
    Eigen::MatrixXd L = Eigen::MatrixXd::NullaryExpr(ldl, n, [&] { return u(rng); });
    for (int j = 0; j < n; ++j) L.col(j).head(j).setConstant(std::numeric_limits<double>::quiet_NaN());
    const Eigen::VectorXd x = Eigen::VectorXd::NullaryExpr(n, [&] { return u(rng); });
    for (const bool transposed : {false, true}) {
      Eigen::VectorXd y = Eigen::VectorXd::Constant(n + 1, 9.0);
      if (transposed) dense::lower_multiply_transposed(L.data(), ldl, n, x.data(), y.data());
      else dense::lower_multiply(L.data(), ldl, n, x.data(), y.data());
      for (int e = 0; e < n; ++e) {
        double want = 0.0;
        if (transposed)
          for (int i = e; i < n; ++i) want += L(i, e) * x(i);
        else
          for (int k = 0; k <= e; ++k) want += L(e, k) * x(k);
        ASSERT_EQ(y(e), want) << "n " << n << " entry " << e << " transposed " << transposed;
      }
      ASSERT_EQ(y(n), 9.0) << "entry beyond the result touched";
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
  // cholesky_prefix names the failing column, and the leading block's factor is right: a
  // matrix whose column 3 (of 6) repeats column 1 fails at 3 (a dependent Gram matrix).
  {
    std::mt19937_64 g = seeded_rng(8);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    Eigen::MatrixXd V = Eigen::MatrixXd::NullaryExpr(9, 6, [&] { return u(g); });
    V.col(3) = V.col(1);
    const Eigen::MatrixXd S = V.transpose() * V;
    Eigen::MatrixXd L = Eigen::MatrixXd::Zero(6, 6);
    Eigen::VectorXd d(6);
    const int ok = dense::cholesky_prefix(S.data(), 6, L.data(), 6, 6, d.data());
    // Rounding may leave a tiny positive pivot at 3; then it fails no later (the next pivots are
    // not all positive either, or the factor reproduces S): the caller's relative pivot test
    // (controller) catches the tiny one.
    if (ok < 6) {
      EXPECT_EQ(ok, 3);
    } else {
      EXPECT_LT(L(3, 3) * L(3, 3), 1e-12 * S(3, 3));
    }
    const Eigen::MatrixXd L3 = L.topLeftCorner(3, 3).triangularView<Eigen::Lower>();
    EXPECT_LE((L3 * L3.transpose() - S.topLeftCorner(3, 3)).norm(), 1e-13 * S.norm());
    EXPECT_EQ(dense::cholesky_prefix(indefinite, 2, l, 2, 2, inv), 0);
    EXPECT_EQ(dense::cholesky_prefix(singular, 2, l, 2, 2, inv), 1);
  }
  // A random SPD matrix made indefinite by one negative eigenvalue, at several sizes.
  std::mt19937_64 rng = seeded_rng(5);
  for (int n = 2; n <= 30; n += 7) {
    Eigen::MatrixXd A = random_spd(n, kCond, kScale, rng);
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(A);
    A -= 2.0 * es.eigenvalues()(0) * es.eigenvectors().col(0) * es.eigenvectors().col(0).transpose();
    Eigen::MatrixXd L = Eigen::MatrixXd::Zero(n, n);
    Eigen::VectorXd d(n);
    EXPECT_FALSE(dense::cholesky(A.data(), n, L.data(), n, n, d.data())) << "n " << n;
  }
}

}  // namespace
}  // namespace fmpc::qp::test
