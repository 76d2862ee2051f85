#include <fmpc/qp/cholesky.hpp>

#include <cmath>
#include <cstddef>
#include <type_traits>

namespace fmpc::qp::dense {

// Each kernel is compiled twice, for the build's target (the presets: x86-64-v2, SSE4.2) and for
// AVX2, and the loader picks the AVX2 one where the CPU has it (GCC function multi-versioning,
// an ifunc: x86-64 Linux with glibc only; not under the sanitizers). AVX2 without FMA, and this
// file is compiled with -ffp-contract=off (qp/CMakeLists.txt), so no clone fuses a multiply and
// an add: four doubles per instruction and the same roundings in both clones, whatever -march.
#if defined(__x86_64__) && defined(__linux__) && defined(__GLIBC__) && defined(__GNUC__) && !defined(__clang__) && \
    !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
#define FMPC_DENSE_KERNEL __attribute__((target_clones("avx2", "default")))
#else
#define FMPC_DENSE_KERNEL
#endif

namespace {
inline double* col(double* m, int ld, int j) { return m + static_cast<std::ptrdiff_t>(ld) * j; }
inline const double* col(const double* m, int ld, int j) { return m + static_cast<std::ptrdiff_t>(ld) * j; }

// Covers [begin, end) with consecutive blocks, 8 wide while they fit, then 4, 2 and 1: calls
// block(std::integral_constant<int, W>{}, start) for each (W known at compile time, so that a
// block's partial sums stay in registers). Inlined into each clone of the calling kernel.
template <class Block>
[[gnu::always_inline]] inline void for_blocks(int begin, int end, Block&& block) {
  int i = begin;
  for (; i + 8 <= end; i += 8) block(std::integral_constant<int, 8>{}, i);
  if (i + 4 <= end) {
    block(std::integral_constant<int, 4>{}, i);
    i += 4;
  }
  if (i + 2 <= end) {
    block(std::integral_constant<int, 2>{}, i);
    i += 2;
  }
  if (i < end) block(std::integral_constant<int, 1>{}, i);
}
}  // namespace

namespace {
// Rows [i0, i0 + W) of column j of the left-looking Cholesky: a(i, j) - sum_{k<j} L(i, k) L(j, k),
// the W partial sums held in registers over the whole k loop.
template <int W>
inline void cholesky_update_block(const double* a, int lda, double* l, int ldl, int i0, int j) {
  double acc[W];
  const double* aj = a + static_cast<std::ptrdiff_t>(lda) * j + i0;
  for (int r = 0; r < W; ++r) acc[r] = aj[r];
  for (int k = 0; k < j; ++k) {
    const double* ck = l + static_cast<std::ptrdiff_t>(ldl) * k;
    const double ljk = ck[j];
    for (int r = 0; r < W; ++r) acc[r] -= ck[i0 + r] * ljk;
  }
  double* cj = l + static_cast<std::ptrdiff_t>(ldl) * j + i0;
  for (int r = 0; r < W; ++r) cj[r] = acc[r];
}
}  // namespace

bool cholesky(const double* a, int lda, double* l, int ldl, int n, double* inv_diag) {
  return cholesky_prefix(a, lda, l, ldl, n, inv_diag) == n;
}

FMPC_DENSE_KERNEL int cholesky_prefix(const double* a, int lda, double* l, int ldl, int n, double* inv_diag,
                                      int first, double relative_pivot) {
  // Left-looking (column by column): L(j:n, j) = (A(j:n, j) - L(j:n, 0:j) L(j, 0:j)') / L(j, j),
  // eight (then four, two, one) rows of column j at a time. In place is safe: column j of A is
  // read only by the block that overwrites it, before it does.
  for (int j = first; j < n; ++j) {
    const double ajj = a[static_cast<std::ptrdiff_t>(lda) * j + j];  // read before an in-place update
    for_blocks(j, n, [&](auto w, int i) [[gnu::always_inline]] {
      cholesky_update_block<decltype(w)::value>(a, lda, l, ldl, i, j);
    });
    double* cj = col(l, ldl, j);
    const double d = cj[j];
    if (!(d > 0.0) || !(d > relative_pivot * ajj)) return j;
    const double r = std::sqrt(d);
    const double inv = 1.0 / r;
    cj[j] = r;
    inv_diag[j] = inv;
    for (int q = j + 1; q < n; ++q) cj[q] *= inv;
  }
  return n;
}

FMPC_DENSE_KERNEL void forward(const double* l, int ldl, const double* inv_diag, int n, double* b) {
  // Column-oriented: b_j /= L(j, j), then b(j+1:n) -= L(j+1:n, j) b_j (contiguous column).
  for (int j = 0; j < n; ++j) {
    const double* cj = col(l, ldl, j);
    const double bj = b[j] * inv_diag[j];
    b[j] = bj;
    for (int i = j + 1; i < n; ++i) b[i] -= cj[i] * bj;
  }
}

FMPC_DENSE_KERNEL void backward(const double* l, int ldl, const double* inv_diag, int n, double* b) {
  // L' x = b from the last row up, column-oriented on L': x_i = b_i / L(i, i), then
  // b(0:i) -= L(i, 0:i)' x_i. Independent updates (a dot product per row would be one dependent
  // chain of additions, latency-bound at this size: 1.5x slower).
  for (int i = n - 1; i >= 0; --i) {
    const double xi = b[i] * inv_diag[i];
    b[i] = xi;
    for (int j = 0; j < i; ++j) b[j] -= l[static_cast<std::ptrdiff_t>(ldl) * j + i] * xi;
  }
}

void remove_row_column_lower(double* m, int ldm, int n, int k) {
  for (int c = 0; c < k; ++c) {
    double* mc = col(m, ldm, c);
    for (int i = k; i + 1 < n; ++i) mc[i] = mc[i + 1];
  }
  for (int c = k; c + 1 < n; ++c) {
    double* mc = col(m, ldm, c);
    const double* next = col(m, ldm, c + 1);
    for (int i = c; i + 1 < n; ++i) mc[i] = next[i + 1];
  }
}

namespace {
// Rows i of the columns [c0, c0 + W) of V: v_i = (v_i - sum_{j<i} L(i, j) v_j) / L(i, i), the W
// partial sums held in registers over the whole j loop (W known at compile time).
template <int W>
inline void forward_rows_block(const double* l, int ldl, const double* inv_diag, int n, double* v, int ldv) {
  for (int i = 0; i < n; ++i) {
    double acc[W];
    double* vi = v + static_cast<std::ptrdiff_t>(ldv) * i;
    for (int c = 0; c < W; ++c) acc[c] = vi[c];
    for (int j = 0; j < i; ++j) {
      const double lij = l[static_cast<std::ptrdiff_t>(ldl) * j + i];
      const double* vj = v + static_cast<std::ptrdiff_t>(ldv) * j;
      for (int c = 0; c < W; ++c) acc[c] -= lij * vj[c];
    }
    const double d = inv_diag[i];
    for (int c = 0; c < W; ++c) vi[c] = acc[c] * d;
  }
}
}  // namespace

FMPC_DENSE_KERNEL void forward_rows(const double* l, int ldl, const double* inv_diag, int n, double* v, int k,
                                    int ldv) {
  // Row-oriented, eight (then four, two, one) right-hand sides at a time.
  for_blocks(0, k, [&](auto w, int c) [[gnu::always_inline]] {
    forward_rows_block<decltype(w)::value>(l, ldl, inv_diag, n, v + c, ldv);
  });
}

namespace {
// Rows [i0, i0 + W) of column j of H += G G', the W sums in registers over the k columns of G.
template <int W>
inline void rank_update_block(const double* g, int ldg, int k, double* h, int ldh, int i0, int j) {
  double* hj = h + static_cast<std::ptrdiff_t>(ldh) * j + i0;
  double acc[W];
  for (int r = 0; r < W; ++r) acc[r] = hj[r];
  for (int c = 0; c < k; ++c) {
    const double* gc = g + static_cast<std::ptrdiff_t>(ldg) * c;
    const double gjc = gc[j];
    for (int r = 0; r < W; ++r) acc[r] += gc[i0 + r] * gjc;
  }
  for (int r = 0; r < W; ++r) hj[r] = acc[r];
}
}  // namespace

FMPC_DENSE_KERNEL void rank_update_lower(const double* g, int ldg, int n, int k, double* h, int ldh) {
  if (k <= 0) return;
  for (int j = 0; j < n; ++j)
    for_blocks(j, n, [&](auto w, int i) [[gnu::always_inline]] {
      rank_update_block<decltype(w)::value>(g, ldg, k, h, ldh, i, j);
    });
}

namespace {
// S(r0 + r, c) for r in [0, W): the sum over the rows i of V of V(i, r0 + r) V(i, c), in registers.
template <int W>
inline void gram_block(const double* v, int ldv, int n, int r0, int c, double* s, int lds) {
  double acc[W] = {};
  for (int i = 0; i < n; ++i) {
    const double* vi = v + static_cast<std::ptrdiff_t>(ldv) * i;
    const double vc = vi[c];
    for (int r = 0; r < W; ++r) acc[r] += vi[r0 + r] * vc;
  }
  double* sc = s + static_cast<std::ptrdiff_t>(lds) * c + r0;
  for (int r = 0; r < W; ++r) sc[r] = acc[r];
}
}  // namespace

FMPC_DENSE_KERNEL void gram_lower_rows(const double* v, int ldv, int n, int k, double* s, int lds) {
  for (int c = 0; c < k; ++c)
    for_blocks(c, k, [&](auto w, int r) [[gnu::always_inline]] { gram_block<decltype(w)::value>(v, ldv, n, r, c, s, lds); });
}

namespace {
// Rows [i0, i0 + W) of y = A x, the W sums in registers over the columns.
template <int W>
inline void multiply_block(const double* a, int lda, int cols, const double* x, double* y, int i0) {
  double acc[W] = {};
  for (int c = 0; c < cols; ++c) {
    const double* ac = a + static_cast<std::ptrdiff_t>(lda) * c + i0;
    const double xc = x[c];
    for (int r = 0; r < W; ++r) acc[r] += ac[r] * xc;
  }
  for (int r = 0; r < W; ++r) y[i0 + r] = acc[r];
}
// Columns [c0, c0 + W) of y = A' x: W dot products with x at once (independent chains).
template <int W>
inline void multiply_transposed_block(const double* a, int lda, int rows, const double* x, double* y, int c0) {
  double acc[W] = {};
  for (int i = 0; i < rows; ++i) {
    const double xi = x[i];
    for (int c = 0; c < W; ++c) acc[c] += a[static_cast<std::ptrdiff_t>(lda) * (c0 + c) + i] * xi;
  }
  for (int c = 0; c < W; ++c) y[c0 + c] = acc[c];
}
// Rows [i0, i0 + W) of y = L x, L lower triangular: the columns before i0 whole, then the
// triangle (row i0 + r takes columns up to i0 + r), each sum in column order.
template <int W>
inline void lower_multiply_block(const double* l, int ldl, const double* x, double* y, int i0) {
  double acc[W] = {};
  for (int k = 0; k < i0; ++k) {
    const double* lk = l + static_cast<std::ptrdiff_t>(ldl) * k + i0;
    const double xk = x[k];
    for (int r = 0; r < W; ++r) acc[r] += lk[r] * xk;
  }
  for (int k = i0; k < i0 + W; ++k) {
    const double* lk = l + static_cast<std::ptrdiff_t>(ldl) * k;
    const double xk = x[k];
    for (int r = k - i0; r < W; ++r) acc[r] += lk[i0 + r] * xk;
  }
  for (int r = 0; r < W; ++r) y[i0 + r] = acc[r];
}
// Columns [c0, c0 + W) of y = L' x: column c0 + c sums rows c0 + c .. n-1 in order (the
// triangle first, then the rows below the block, all W at once).
template <int W>
inline void lower_multiply_transposed_block(const double* l, int ldl, int n, const double* x, double* y, int c0) {
  double acc[W] = {};
  for (int i = c0; i < c0 + W; ++i) {
    const double xi = x[i];
    for (int c = 0; c <= i - c0; ++c) acc[c] += l[static_cast<std::ptrdiff_t>(ldl) * (c0 + c) + i] * xi;
  }
  for (int i = c0 + W; i < n; ++i) {
    const double xi = x[i];
    for (int c = 0; c < W; ++c) acc[c] += l[static_cast<std::ptrdiff_t>(ldl) * (c0 + c) + i] * xi;
  }
  for (int c = 0; c < W; ++c) y[c0 + c] = acc[c];
}
}  // namespace

FMPC_DENSE_KERNEL void lower_multiply(const double* l, int ldl, int n, const double* x, double* y) {
  for_blocks(0, n, [&](auto w, int i) [[gnu::always_inline]] {
    lower_multiply_block<decltype(w)::value>(l, ldl, x, y, i);
  });
}

FMPC_DENSE_KERNEL void lower_multiply_transposed(const double* l, int ldl, int n, const double* x, double* y) {
  for_blocks(0, n, [&](auto w, int c) [[gnu::always_inline]] {
    lower_multiply_transposed_block<decltype(w)::value>(l, ldl, n, x, y, c);
  });
}

FMPC_DENSE_KERNEL void multiply(const double* a, int lda, int rows, int cols, const double* x, double* y) {
  for_blocks(0, rows, [&](auto w, int i) [[gnu::always_inline]] {
    multiply_block<decltype(w)::value>(a, lda, cols, x, y, i);
  });
}

FMPC_DENSE_KERNEL void multiply_transposed(const double* a, int lda, int rows, int cols, const double* x, double* y) {
  for_blocks(0, cols, [&](auto w, int c) [[gnu::always_inline]] {
    multiply_transposed_block<decltype(w)::value>(a, lda, rows, x, y, c);
  });
}

FMPC_DENSE_KERNEL void rank_one_sub(double* a, int lda, int rows, int cols, const double* u, const double* v) {
  for (int c = 0; c < cols; ++c) {
    double* ac = a + static_cast<std::ptrdiff_t>(lda) * c;
    const double vc = v[c];
    for (int i = 0; i < rows; ++i) ac[i] -= u[i] * vc;
  }
}

}  // namespace fmpc::qp::dense
