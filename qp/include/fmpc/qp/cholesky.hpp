// fmpc::qp::dense: Cholesky factorisation and triangular solves for small dense matrices
// (n up to a few hundred), column-major with a leading dimension, on caller-owned storage.
// Owns: nothing. Uses: nothing. Used by: the solver (qp::Solver, qp::WorkingSet) and mpc (the
// controller's factor of H, issue 4).
//
// At the controller's sizes (n = 3 Hu = 15-30) Eigen's LLT spends more in blocking and packing
// than in arithmetic; these kernels do the same O(n^3 / 3) work as loops whose partial sums stay
// in registers (blocks of 8, 4, 2, 1 rows or right-hand sides) and never allocate. Same results
// as Eigen's LLT to rounding (qp/tests/test_cholesky.cpp). On x86-64 Linux (glibc) each kernel
// is also built for AVX2 and picked at load time, with the same roundings (no FMA).
#pragma once

namespace fmpc::qp::dense {

//! A = L L' for a symmetric positive definite A (n x n; only its lower triangle is read).
//! Writes L into the lower triangle of l and 1 / L(j, j) into inv_diag[j] (n values; the solves
//! take them, so that no division lies on their critical path). The strict upper triangle of l
//! is not touched. l may be a (in place) when lda == ldl. False when a pivot is not > 0 (not
//! positive definite, or NaN): l and inv_diag are then partly written.
bool cholesky(const double* a, int lda, double* l, int ldl, int n, double* inv_diag);

//! As cholesky(), returning how many leading columns were factored: n on success, else the
//! column j whose pivot is not > 0 (columns 0..j-1 of l and inv_diag are then the factor of the
//! leading j x j block; column j of l is overwritten, the columns after it are not touched).
//! A pivot fails when it is not > relative_pivot * A(j, j) (0: not > 0; a small positive value
//! catches columns that depend on the earlier ones to rounding). Columns 0..first-1 of l (and
//! inv_diag) are taken as already factored: the factorisation resumes at column `first`
//! (left-looking: column j reads only a's column j and l's columns before it).
int cholesky_prefix(const double* a, int lda, double* l, int ldl, int n, double* inv_diag, int first = 0,
                    double relative_pivot = 0.0);

//! b := L^-1 b (forward substitution), L lower triangular (n x n), inv_diag as cholesky() wrote.
void forward(const double* l, int ldl, const double* inv_diag, int n, double* b);

//! b := L^-T b (back substitution with the transpose).
void backward(const double* l, int ldl, const double* inv_diag, int n, double* b);

//! V := L^-1 V for k right-hand sides stored by rows: row i (k contiguous values) at v + i ldv.
//! One pass over L per block of up to eight right-hand sides; each column's result is bit for bit
//! forward() on that column.
void forward_rows(const double* l, int ldl, const double* inv_diag, int n, double* v, int k, int ldv);

//! Deletes row and column k of the lower triangle of the n x n matrix m (what follows moves up
//! and left; row and column n-1 are left as they were). After an in-place cholesky_prefix()
//! returned k, the columns before k stay the factor of the remaining rows and the columns from k
//! on the remaining matrix, so the factorisation can resume at k (out of place, a needs the same
//! removal).
void remove_row_column_lower(double* m, int ldm, int n, int k);

//! Lower triangle of H (n x n) += G G', G (n x k) column-major: a rank-k update, each block of
//! up to eight rows of a column of H updated by all k columns of G at once. The strict upper
//! triangle of h is not touched.
void rank_update_lower(const double* g, int ldg, int n, int k, double* h, int ldh);

//! Lower triangle of S (k x k, column-major) := V'V for V (n x k) stored by rows as in
//! forward_rows. The strict upper triangle of s is not touched.
void gram_lower_rows(const double* v, int ldv, int n, int k, double* s, int lds);

//! y := A x for A (rows x cols, column-major, leading dimension lda): blocks of up to eight rows
//! whose partial sums stay in registers over the columns; each y_i sums the columns in order.
void multiply(const double* a, int lda, int rows, int cols, const double* x, double* y);

//! y := A' x (cols values) for A as in multiply(): blocks of up to eight columns at a time, each
//! a dot product with x summed over the rows in order.
void multiply_transposed(const double* a, int lda, int rows, int cols, const double* x, double* y);

//! y := L x for L lower triangular (n x n; its strict upper triangle is not read), rows in blocks
//! of up to eight; each y_i sums its columns in order. y must not overlap x.
void lower_multiply(const double* l, int ldl, int n, const double* x, double* y);

//! y := L' x for L as in lower_multiply(), columns in blocks of up to eight; each y_j sums rows
//! j..n-1 in order. y must not overlap x.
void lower_multiply_transposed(const double* l, int ldl, int n, const double* x, double* y);

//! A := A - u v' for A (rows x cols, column-major), u (rows), v (cols): a rank-one update.
void rank_one_sub(double* a, int lda, int rows, int cols, const double* u, const double* v);

}  // namespace fmpc::qp::dense
