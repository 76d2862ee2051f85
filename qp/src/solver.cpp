// qp::Solver: settings, setup (the factor of H), outputs (solver.hpp for the problem and method;
// dual.cpp for the iterations).
#include "solver_impl.hpp"

#include <algorithm>
#include <cstring>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

namespace fmpc::qp {

const char* to_string(Status s) {
  switch (s) {
    case Status::kOptimal: return "optimal";
    case Status::kInfeasible: return "infeasible";
    case Status::kIterationLimit: return "iteration_limit";
    case Status::kNonConvex: return "non_convex";
    case Status::kInvalidInput: return "invalid_input";
  }
  return "unknown";
}

void Settings::validate() const {
  if (max_iterations < 0)
    throw std::invalid_argument("qp settings: max_iterations " + std::to_string(max_iterations) +
                                " should be >= 0 (0 means automatic)");
  if (!(std::isfinite(tolerance) && tolerance > 0.0 && tolerance < 1e-2))
    throw std::invalid_argument("qp settings: tolerance " + std::to_string(tolerance) +
                                " should be in (0, 1e-2)");
  if (guess_rounds < 0)
    throw std::invalid_argument("qp settings: guess_rounds " + std::to_string(guess_rounds) + " should be >= 0");
  const std::pair<const char*, double> small[] = {{"guess_primal_tolerance", guess_primal_tolerance},
                                                  {"guess_dual_tolerance", guess_dual_tolerance},
                                                  {"guess_pivot", guess_pivot}};
  for (const auto& [name, value] : small)
    if (!(std::isfinite(value) && value > 0.0 && value < 1e-2))
      throw std::invalid_argument(std::string("qp settings: ") + name + " " + std::to_string(value) +
                                  " should be in (0, 1e-2)");
}

namespace {
using MatRef = Eigen::Ref<const Eigen::MatrixXd>;
using VecRef = Eigen::Ref<const Eigen::VectorXd>;
}  // namespace

Status Solver::Impl::finish(Status st) {
  status = st;
  if (!x.head(n).allFinite()) {  // numerical breakdown guard: never hand out a non-finite x
    if (x0.head(n).allFinite()) x.head(n) = x0.head(n);
    else x.head(n).setZero();
    if (status == Status::kOptimal) status = Status::kIterationLimit;
  }
  out_n = n;
  x_out_current = bound_out_current = false;
  bmu.head(n).setZero();
  active_out.clear();
  for (int j = 0; j < q; ++j) {
    const int id = act[static_cast<size_t>(j)];
    if (id >= m && id < m + n) bmu(id - m) -= u(j);
    else if (id >= m + n) bmu(id - m - n) += u(j);
    active_out.push_back(decode(id));
  }
  warm.assign(active_out.begin(), active_out.end());
  // Objective 1/2 |L'x|^2 + f'x.
  double quad = 0.0;
  for (int i = 0; i < n; ++i) {
    const double t = L.col(i).segment(i, n - i).dot(x.segment(i, n - i));
    quad += t * t;
  }
  obj = 0.5 * quad + f_->dot(x.head(n));
  out_m = m;
  cons_mult_current = false;
  return status;
}

void Solver::Impl::fail(Status st, int nn) {
  status = st;
  for (int j = 0; j < q; ++j) is_active[static_cast<size_t>(act[static_cast<size_t>(j)])] = 0;
  q = 0;
  m = 0;
  iterations = 0;
  obj = 0.0;
  out_m = 0;
  active_out.clear();
  warm.clear();
  out_n = std::max(nn, 0);
  x.head(out_n).setZero();
  bmu.head(out_n).setZero();
  x_out_current = bound_out_current = false;
  cons_mult_current = false;
}

Status Solver::Impl::prepare_h(const MatRef& H) {
  const int nn = static_cast<int>(H.rows());
  n = 0;
  j0_cached = false;
  if (nn < 1 || nn > max_n || H.cols() != nn) return Status::kInvalidInput;
  if (!H.allFinite()) return Status::kInvalidInput;
  const double hmax = H.cwiseAbs().maxCoeff();
  for (int j = 0; j < nn; ++j)
    for (int i = j + 1; i < nn; ++i)
      if (std::abs(H(i, j) - H(j, i)) > kSymmetry * hmax) return Status::kInvalidInput;
  // Cholesky H = L L' in place (qp::dense). A pivot L_jj^2 not above kPivot H_jj (or not > 0)
  // means numerically singular or indefinite.
  auto Lb = L.topLeftCorner(nn, nn);
  Lb.triangularView<Eigen::Lower>() = H.triangularView<Eigen::Lower>();
  for (int j = 0; j < nn; ++j)
    if (!(H(j, j) > 0.0)) return Status::kNonConvex;
  if (dense::cholesky_prefix(L.data(), ld(), L.data(), ld(), nn, l_inv.data(), 0, kPivot) != nn) return Status::kNonConvex;
  for (int j = 0; j < nn; ++j) L.col(j).head(j).setZero();
  n = nn;
  j0_ready = false;
  return Status::kOptimal;
}

Status Solver::Impl::prepare_l(const MatRef& Lin) {
  const int nn = static_cast<int>(Lin.rows());
  const bool had_j0 = n == nn && (j0_ready || j0_cached);
  n = 0;
  j0_cached = false;
  if (nn < 1 || nn > max_n || Lin.cols() != nn) return Status::kInvalidInput;
  for (int j = 0; j < nn; ++j)
    for (int i = j; i < nn; ++i)
      if (!std::isfinite(Lin(i, j))) return Status::kInvalidInput;
  // The same factor as the one held (bit for bit): its inverse J0 stays valid.
  bool same = had_j0;
  for (int j = 0; j < nn && same; ++j)
    same = std::memcmp(L.col(j).data() + j, Lin.col(j).data() + j, sizeof(double) * static_cast<size_t>(nn - j)) == 0;
  for (int j = 0; j < nn; ++j) {
    L.col(j).head(j).setZero();
    L.col(j).segment(j, nn - j) = Lin.col(j).segment(j, nn - j);
  }
  // H_jj = sum_k L_jk^2, accumulated by columns (contiguous).
  tmp.head(nn).setZero();
  for (int k = 0; k < nn; ++k) tmp.segment(k, nn - k) += L.col(k).segment(k, nn - k).cwiseAbs2();
  for (int j = 0; j < nn; ++j) {
    const double hjj = tmp(j);
    if (!(L(j, j) * L(j, j) > kPivot * hjj) || !(hjj > 0.0)) return Status::kNonConvex;
  }
  for (int j = 0; j < nn; ++j) l_inv(j) = 1.0 / L(j, j);
  n = nn;
  j0_ready = false;
  j0_cached = same;
  return Status::kOptimal;
}

//! J0 = L^-T (upper triangular): solves L' J0 = I. Done lazily, when the first constraint of
//! a solve is added: a solve whose unconstrained optimum is feasible needs only L.
void Solver::Impl::invert_factor() {
  // Column j of L^-T (upper triangular) depends only on the leading (j+1) x (j+1) block of L.
  J0.topLeftCorner(n, n).setZero();
  for (int j = 0; j < n; ++j) {
    double* cj = J0.col(j).data();
    cj[j] = 1.0;
    dense::backward(L.data(), ld(), l_inv.data(), j + 1, cj);
  }
  j0_ready = true;
}


Solver::Solver(int max_n, int max_m, Settings settings) {
  if (max_n < 1) throw std::invalid_argument("qp solver: max_n " + std::to_string(max_n) + " should be >= 1");
  if (max_m < 0) throw std::invalid_argument("qp solver: max_m " + std::to_string(max_m) + " should be >= 0");
  settings.validate();
  impl_ = std::make_unique<Impl>(max_n, max_m, settings);
}
Solver::~Solver() = default;
Solver::Solver(Solver&&) noexcept = default;
Solver& Solver::operator=(Solver&&) noexcept = default;

Status Solver::solve(const MatRef& H, const VecRef& f, const VecRef& lb, const VecRef& ub, const MatRef& A,
                     const VecRef& b, bool warm_start) {
  Impl& im = *impl_;
  if (warm_start && im.holds_hessian(H)) return im.solve(f, lb, ub, A, b, true);
  im.h_held = false;
  const Status st = im.prepare_h(H);
  if (st != Status::kOptimal) {
    im.fail(st, (H.rows() >= 1 && H.rows() <= im.max_n && f.size() == H.rows()) ? static_cast<int>(H.rows()) : -1);
    return st;
  }
  const int n = im.n;
  for (int j = 0; j < n; ++j) std::memcpy(im.H_held.col(j).data(), H.col(j).data(), sizeof(double) * static_cast<size_t>(n));
  im.h_held = true;
  return im.solve(f, lb, ub, A, b, warm_start);
}

//! True if L factors H bit for bit as given to the last solve(H) (n x n, every entry compared).
bool Solver::Impl::holds_hessian(const MatRef& H) const {
  if (!h_held || n < 1 || H.rows() != n || H.cols() != n) return false;
  for (int j = 0; j < n; ++j)
    if (std::memcmp(H_held.col(j).data(), H.col(j).data(), sizeof(double) * static_cast<size_t>(n)) != 0) return false;
  return true;
}

Status Solver::prepare(const MatRef& H) {
  impl_->h_held = false;
  const Status st = impl_->prepare_h(H);
  if (st != Status::kOptimal) impl_->fail(st, -1);
  else impl_->invert_factor();  // a prepared Hessian serves many solves: form J0 now
  return st;
}
Status Solver::prepare_factor(const MatRef& L) {
  // J0 = L^-T is formed by the first solve that adds a constraint (none if the unconstrained
  // optimum or a guessed working set is the answer: those need L only).
  impl_->h_held = false;
  const Status st = impl_->prepare_l(L);
  if (st != Status::kOptimal) impl_->fail(st, -1);
  return st;
}
Status Solver::solve_prepared(const VecRef& f, const VecRef& lb, const VecRef& ub, const MatRef& A, const VecRef& b,
                              bool warm_start) {
  return impl_->solve(f, lb, ub, A, b, warm_start);
}

void Solver::set_warm_start(std::span<const ActiveConstraint> active) {
  impl_->guess_given = true;
  impl_->warm.clear();
  for (const ActiveConstraint& c : active) {
    if (static_cast<int>(impl_->warm.size()) >= impl_->max_n) break;
    impl_->warm.push_back(c);
  }
}

const Eigen::VectorXd& Solver::x() const {
  Impl& im = *impl_;
  if (!im.x_out_current) {
    if (im.x_out.size() != im.out_n) im.x_out.resize(im.out_n);
    im.x_out = im.x.head(im.out_n);
    im.x_out_current = true;
  }
  return im.x_out;
}
const Eigen::VectorXd& Solver::bound_multipliers() const {
  Impl& im = *impl_;
  if (!im.bound_out_current) {
    if (im.bound_out.size() != im.out_n) im.bound_out.resize(im.out_n);
    im.bound_out = im.bmu.head(im.out_n);
    im.bound_out_current = true;
  }
  return im.bound_out;
}
Eigen::Map<const Eigen::VectorXd> Solver::solution() const {
  return Eigen::Map<const Eigen::VectorXd>(impl_->x.data(), impl_->out_n);
}
const Eigen::VectorXd& Solver::constraint_multipliers() const {
  Impl& im = *impl_;
  if (!im.cons_mult_current) {
    if (im.cons_mult.size() != im.out_m) im.cons_mult.resize(im.out_m);
    im.cons_mult.setZero();
    for (int j = 0; j < im.q; ++j) {
      const int id = im.act[static_cast<size_t>(j)];
      if (id < im.out_m) im.cons_mult(id) = im.u(j);
    }
    im.cons_mult_current = true;
  }
  return im.cons_mult;
}
double Solver::objective() const { return impl_->obj; }
int Solver::iterations() const { return impl_->iterations; }
int Solver::active_count() const { return static_cast<int>(impl_->active_out.size()); }
std::span<const ActiveConstraint> Solver::active_set() const { return impl_->active_out; }
Eigen::Map<const Eigen::VectorXd> Solver::active_multipliers() const {
  return Eigen::Map<const Eigen::VectorXd>(impl_->u.data(), static_cast<Eigen::Index>(impl_->active_out.size()));
}
int Solver::max_n() const { return impl_->max_n; }
int Solver::max_m() const { return impl_->max_m; }

}  // namespace fmpc::qp
