// fmpc::qp::dense: Cholesky factorisation and triangular solves for small dense matrices
// (n up to a few hundred), column-major with a leading dimension, on caller-owned storage.
// Owns: nothing. Uses: nothing. Used by: mpc (the controller's factor of H, issue 4).
//
// At the controller's sizes (n = 3 Hu = 15-30) Eigen's LLT spends more in blocking and packing
// than in arithmetic; these kernels do the same O(n^3 / 3) work as plain loops over contiguous
// columns (the compiler vectorises them) and never allocate. Same results as Eigen's LLT to
// rounding (tests/test_cholesky.cpp).
#pragma once

namespace fmpc::qp::dense {

//! A = L L' for a symmetric positive definite A (n x n; only its lower triangle is read).
//! Writes L into the lower triangle of l and 1 / L(j, j) into inv_diag[j] (n values; the solves
//! take them, so that no division lies on their critical path). The strict upper triangle of l
//! is not touched. l may be a (in place) when lda == ldl. False when a pivot is not > 0 (not
//! positive definite, or NaN): l and inv_diag are then partly written.
bool cholesky(const double* a, int lda, double* l, int ldl, int n, double* inv_diag);

//! b := L^-1 b (forward substitution), L lower triangular (n x n), inv_diag as cholesky() wrote.
void forward(const double* l, int ldl, const double* inv_diag, int n, double* b);

//! b := L^-T b (back substitution with the transpose).
void backward(const double* l, int ldl, const double* inv_diag, int n, double* b);

//! V := L^-1 V for k right-hand sides stored by rows: row i (k contiguous values) at v + i ldv.
//! One pass over L for all of them (k columns of a column-major V would need k passes).
void forward_rows(const double* l, int ldl, const double* inv_diag, int n, double* v, int k, int ldv);

//! Lower triangle of H (n x n) += G G', G (n x k) column-major: a rank-k update, four columns of
//! G per pass over H. The strict upper triangle of h is not touched.
void rank_update_lower(const double* g, int ldg, int n, int k, double* h, int ldh);

//! Lower triangle of S (k x k, column-major) := V'V for V (n x k) stored by rows as in
//! forward_rows. The strict upper triangle of s is not touched.
void gram_lower_rows(const double* v, int ldv, int n, int k, double* s, int lds);

}  // namespace fmpc::qp::dense
