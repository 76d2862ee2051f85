// The horizon-averaged terms of one pair (paper formulation): the soft term (Eq. 26-28
// collision, Eq. 30-32 connectivity, convexified) and the hard row on the linearised squared
// average distance (Eq. 24), an explicit row on U:
//   Eq. 25 (collision):    delta_bar^2 >= r^2, i.e. -grad'U <= ||e0||^2/Hp - r^2, r = D + margin;
//   Eq. 29 (connectivity): delta_bar^2 <= E^2, i.e.  grad'U <= E^2 - ||e0||^2/Hp.
#include "impl.hpp"

#include <cmath>

namespace fmpc {

using namespace controller;

// e0 = P_X x_i(k) - Y (Eq. 23) already in `e0`.
void Controller::Impl::averaged_pair(terms::Limit kind, int group, const Eigen::Vector3d& mask3, double limit,
                                     double gain, double range, double eps, bool soft, bool hard, double hard_limit) {
  // What the soft term and the hard row share: ||e0||^2 and the sums of P_U' e0 (once per pair).
  const double e0_squared = e0.squaredNorm();
  hz.transpose_sums(e0, pair_sums);
  if (soft) {
    // Eq. 26-28 / 30-32 convexified (terms::add_averaged_soft), its Hessian terms accumulated:
    // rank-one parts as columns of Gsoft, Kronecker parts as per-axis coefficients, added to H
    // once for all pairs (add_soft_hessians).
    h_soft = true;
    const terms::QuadraticModel qm =
        terms::averaged_soft_model(hz, kind, e0_squared, pair_sums, limit, gain, range, eps, grad);
    if (qm.active) {
      f += qm.potential.d1 * grad;  // Eq. 27 / 31
      if (qm.rank1_kept > 0.0 && n_soft < Gsoft.cols()) Gsoft.col(n_soft++) = std::sqrt(qm.rank1_kept) * grad;
      if (qm.pp_kept > 0.0) pp_soft += (qm.pp_kept * T * T / hp) * mask3;
    }
  }
  if (!hard || n_exp >= Aexp.rows()) return;
  const double v = terms::linearised_average_distance(hz, e0_squared, pair_sums, grad);
  const bool collision = kind == terms::Limit::kCollision;
  Aexp.row(n_exp) = (collision ? -1.0 : 1.0) * grad.transpose();
  bexp(n_exp) = collision ? v - hard_limit * hard_limit : hard_limit * hard_limit - v;
  exp_group[n_exp] = group;
  ++n_exp;
}

double Controller::Impl::averaged_value(int index, const VecRef& Uv) const { return Aexp.row(index).dot(Uv) - bexp(index); }

double Controller::Impl::averaged_normal(int index, double* a) const {
  for (int j = 0; j < n; ++j) a[j] = Aexp(index, j);
  return bexp(index);
}

int Controller::Impl::check_averaged(const VecRef& Uv, bool relaxed, bool dry) {
  int violated = 0;
  for (int i = 0; i < n_exp; ++i) {
    if (exp_in[i] || !(averaged_value(i, Uv) > allowed(exp_group[i], relaxed))) continue;
    if (dry) return 1;
    violated += select(RowKind::kAveraged, i, exp_group[i]);
  }
  return violated;
}

// Few (one per pair): all of them are handed over.
void Controller::Impl::screen_averaged() {
  for (int i = 0; i < n_exp; ++i) select(RowKind::kAveraged, i, exp_group[i]);
}

void Controller::Impl::remembered_averaged(const VecRef& Uv, double tol, qp::RowVisitor& visit) const {
  for (int i = 0; i < n_exp; ++i)
    if (averaged_value(i, Uv) > tol * (1.0 + std::abs(bexp(i)))) visit(row_id(RowKind::kAveraged, i));
}

}  // namespace fmpc
