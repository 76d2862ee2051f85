#include <fmpc/qp/cholesky.hpp>

#include <cmath>
#include <cstddef>

namespace fmpc::qp::dense {

namespace {
inline double* col(double* m, int ld, int j) { return m + static_cast<std::ptrdiff_t>(ld) * j; }
inline const double* col(const double* m, int ld, int j) { return m + static_cast<std::ptrdiff_t>(ld) * j; }
}  // namespace

bool cholesky(const double* a, int lda, double* l, int ldl, int n, double* inv_diag) {
  // Left-looking (column by column): L(j:n, j) = (A(j:n, j) - L(j:n, 0:j) L(j, 0:j)') / L(j, j).
  // The update by earlier columns is taken four at a time (one pass over column j per four).
  for (int j = 0; j < n; ++j) {
    double* cj = col(l, ldl, j);
    if (l != a || ldl != lda) {
      const double* aj = col(a, lda, j);
      for (int i = j; i < n; ++i) cj[i] = aj[i];
    }
    int k = 0;
    for (; k + 3 < j; k += 4) {
      const double* c0 = col(l, ldl, k);
      const double* c1 = col(l, ldl, k + 1);
      const double* c2 = col(l, ldl, k + 2);
      const double* c3 = col(l, ldl, k + 3);
      const double l0 = c0[j], l1 = c1[j], l2 = c2[j], l3 = c3[j];
      for (int i = j; i < n; ++i) cj[i] -= (c0[i] * l0 + c1[i] * l1) + (c2[i] * l2 + c3[i] * l3);
    }
    for (; k < j; ++k) {
      const double* ck = col(l, ldl, k);
      const double lk = ck[j];
      for (int i = j; i < n; ++i) cj[i] -= ck[i] * lk;
    }
    const double d = cj[j];
    if (!(d > 0.0)) return false;
    const double r = std::sqrt(d);
    const double inv = 1.0 / r;
    cj[j] = r;
    inv_diag[j] = inv;
    for (int i = j + 1; i < n; ++i) cj[i] *= inv;
  }
  return true;
}

void forward(const double* l, int ldl, const double* inv_diag, int n, double* b) {
  // Column-oriented: b_j /= L(j, j), then b(j+1:n) -= L(j+1:n, j) b_j (contiguous column).
  for (int j = 0; j < n; ++j) {
    const double* cj = col(l, ldl, j);
    const double bj = b[j] * inv_diag[j];
    b[j] = bj;
    for (int i = j + 1; i < n; ++i) b[i] -= cj[i] * bj;
  }
}

void backward(const double* l, int ldl, const double* inv_diag, int n, double* b) {
  // L' x = b from the last row up: x_i = (b_i - L(i+1:n, i)' x(i+1:n)) / L(i, i), the dot
  // product in four partial sums (one dependent chain would be latency-bound).
  for (int i = n - 1; i >= 0; --i) {
    const double* ci = col(l, ldl, i);
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    int j = i + 1;
    for (; j + 3 < n; j += 4) {
      s0 += ci[j] * b[j];
      s1 += ci[j + 1] * b[j + 1];
      s2 += ci[j + 2] * b[j + 2];
      s3 += ci[j + 3] * b[j + 3];
    }
    for (; j < n; ++j) s0 += ci[j] * b[j];
    b[i] = (b[i] - ((s0 + s1) + (s2 + s3))) * inv_diag[i];
  }
}

void forward_rows(const double* l, int ldl, const double* inv_diag, int n, double* v, int k, int ldv) {
  for (int j = 0; j < n; ++j) {
    const double* cj = col(l, ldl, j);
    double* vj = v + static_cast<std::ptrdiff_t>(ldv) * j;
    const double d = inv_diag[j];
    for (int c = 0; c < k; ++c) vj[c] *= d;
    for (int i = j + 1; i < n; ++i) {
      const double lij = cj[i];
      if (lij == 0.0) continue;
      double* vi = v + static_cast<std::ptrdiff_t>(ldv) * i;
      for (int c = 0; c < k; ++c) vi[c] -= lij * vj[c];
    }
  }
}

void rank_update_lower(const double* g, int ldg, int n, int k, double* h, int ldh) {
  int c = 0;
  for (; c + 3 < k; c += 4) {
    const double* g0 = col(g, ldg, c);
    const double* g1 = col(g, ldg, c + 1);
    const double* g2 = col(g, ldg, c + 2);
    const double* g3 = col(g, ldg, c + 3);
    for (int j = 0; j < n; ++j) {
      const double a0 = g0[j], a1 = g1[j], a2 = g2[j], a3 = g3[j];
      double* hj = col(h, ldh, j);
      for (int i = j; i < n; ++i) hj[i] += (g0[i] * a0 + g1[i] * a1) + (g2[i] * a2 + g3[i] * a3);
    }
  }
  for (; c < k; ++c) {
    const double* gc = col(g, ldg, c);
    for (int j = 0; j < n; ++j) {
      const double a = gc[j];
      double* hj = col(h, ldh, j);
      for (int i = j; i < n; ++i) hj[i] += gc[i] * a;
    }
  }
}

}  // namespace fmpc::qp::dense
