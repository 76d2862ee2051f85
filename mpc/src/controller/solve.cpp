// The QPs of a step: the screened plain and relaxed QPs handed to qp::Solver with our factor, and
// the fast path for conflicting constraints (issue 4). The result is always the reference path's
// (every row, the plain QP, and if it has no solution the relaxed QP): docs/controller.md.
#include "impl.hpp"

#include <cmath>

namespace fmpc {

using namespace controller;

//! The m_sel selected rows, first cols columns, copied into a_compact (no allocation).
Eigen::Map<Eigen::MatrixXd> Controller::Impl::compact_rows(int cols) {
  Eigen::Map<Eigen::MatrixXd> A(a_compact.get(), m_sel, cols);
  A = Aq.topLeftCorner(m_sel, cols);
  return A;
}

// Hands our Cholesky factor of H (computed for the unconstrained optimum) to the solver, for the
// plain QP (nq = n) or the relaxed one (blockdiag(H, kSlackQuadratic I), factor
// blockdiag(L, sqrt(kSlackQuadratic) I)): no second factorisation, and one per step, not one per
// screening pass.
bool Controller::Impl::prepare_solver(int nq) {
  qp::Status st;
  if (nq == n) {
    st = solver.prepare_factor(Lh);
  } else {
    auto L = Lq.topLeftCorner(nq, nq);
    L.topLeftCorner(n, n) = Lh;
    L.bottomRows(nq - n).setZero();
    for (int g = n; g < nq; ++g) L(g, g) = std::sqrt(kSlackQuadratic);
    st = solver.prepare_factor(L);
  }
  prepared_nq = st == qp::Status::kOptimal ? nq : 0;
  return prepared_nq == nq;
}

void Controller::Impl::enter_relaxed() {
  relaxed_active = true;
  overflow = false;
  const int n_max = static_cast<int>(Hq.rows());
  if (!s.fast_path || sink) {  // the fast path hands the solver its factor; Hq is for the dump
    Hq.setZero();
    Hq.topLeftCorner(n, n) = H;
    for (int g = n; g < n_max; ++g) Hq(g, g) = kSlackQuadratic;
  }
  fq.head(n) = f;
  fq.tail(n_max - n).setConstant(kSlackLinear);
  lbq.head(n) = lb;
  ubq.head(n) = ub;
  lbq.tail(n_max - n).setZero();
  ubq.tail(n_max - n).setConstant(kInf);
  xq.setZero();
}

// The plain (relaxed = false) or relaxed QP on the selected rows; with `screen`, every candidate
// row is checked at the solution and the violated ones join, until none is (at most
// kMaxScreenPasses passes). False: the QP has no solution (or the passes or rows ran out).
bool Controller::Impl::solve_screened(bool relaxed, bool screen, int& iterations) {
  if (relaxed && !relaxed_active) {
    enter_relaxed();
    assign_all_slots();
    guess_pending = s.fast_path;
  }
  int last_nq = -1;
  for (int pass = 0; pass < kMaxScreenPasses; ++pass) {
    const int nq = relaxed ? n + n_slots : n;
    // Fast path: the first pass starts from an earlier step's active set; later passes only
    // append rows, so the previous pass's active set is still valid (warm start).
    bool warm = nq == last_nq;
    if (guess_pending) {
      propose_guess(relaxed);
      warm = !warm_guess.empty();
    } else if (warm && s.fast_path) {
      // The rows just appended are violated at the last pass's optimum: its active set plus them
      // is checked as a whole first (one reduced KKT solve), as a guess.
      solver.set_warm_start(solver.active_set());
    }
    if (relaxed)
      for (int r = 0; r < m_sel; ++r) assign_slot(r, sel_group[r]);
    last_nq = nq;
    qp::Status st;
    if (s.fast_path) {
      // Our Cholesky factor, handed over once per step (issue 4).
      if (prepared_nq != nq && !prepare_solver(nq)) return false;
      // The selected rows copied column-major with leading dimension m_sel (the solver's layout).
      const auto A = compact_rows(nq);
      if (relaxed)
        st = solver.solve_prepared(fq.head(nq), lbq.head(nq), ubq.head(nq), A, bq.head(m_sel), warm);
      else
        st = solver.solve_prepared(f, lb, ub, A, bq.head(m_sel), warm);
    } else if (relaxed) {
      st = solver.solve(Hq.topLeftCorner(nq, nq), fq.head(nq), lbq.head(nq), ubq.head(nq), compact_rows(nq),
                        bq.head(m_sel), warm);
    } else {
      st = solver.solve(H, f, lb, ub, compact_rows(n), bq.head(m_sel), warm);
    }
    iterations += solver.iterations();
    if (st != qp::Status::kOptimal) return false;
    // Robust: the step's budget of active-set changes spent, the safe fallback answers instead.
    if (iteration_budget > 0 && iterations > iteration_budget) return false;
    const auto x = solver.solution();  // a view: no copy, no allocation whatever nq
    xq.head(nq) = x;
    U = x.head(n);
    if (!U.allFinite()) return false;
    hz.positions(x0_cache, U, X);
    bool done = false;
    if (!screen) {
      done = !overflow;
    } else if (add_violated(U, relaxed) == 0) {
      done = true;
    } else if (overflow) {
      return false;
    }
    if (done) {
      // Every final active set is remembered: the next plain QP checks it with our own factor
      // first (solve_remembered_plain, cheap); the solver's own check of a remembered set is
      // tried only for sets of at least kPlainGuessMin members (plain_guess_available).
      remember_active(relaxed);
      return true;
    }
    if (!screen) return false;
  }
  return false;
}

bool Controller::Impl::slacks_zero() const {
  for (int g = 0; g < n_slots; ++g)
    if (xq(n + g) > kZeroSlack) return false;
  return true;
}

// The fast path once the unconstrained optimum is known to violate something (issue 4). The
// result is the one of the reference path (plain QP; if it has no solution, the relaxed QP):
// - a row alone infeasible in the velocity box (certify_infeasible) proves the plain QP
//   infeasible: the relaxed QP only;
// - after a relaxed step the relaxed QP is solved first: if every slack is 0 its solution is
//   feasible for the plain QP and satisfies its KKT conditions (exact penalty), so it is the plain
//   optimum; if not, the multipliers may prove the plain QP infeasible (Farkas); otherwise the
//   plain QP decides, as on the reference path, and the relaxed solution is used if it fails;
// - otherwise the plain QP first, and the relaxed QP if it fails.
bool Controller::Impl::solve_fast(int& iterations, StepStatus& status) {
  auto relaxed_screened = [&] {
    if (solve_screened(true, true, iterations)) return true;
    select_all();
    return solve_screened(true, false, iterations);
  };
  const bool certified = certify_infeasible();
  const bool relaxed_first = certified || recently_relaxed();
  // The plain QP first: a remembered active set checked with our factor, without the solver
  // (not with a QP sink: the dump shows the rows handed to the solver).
  bool plain_tried = false;
  if (!relaxed_first && !sink && plain_guess_available(1)) {
    if (solve_remembered_plain(iterations)) {
      status = StepStatus::kOptimal;
      return true;
    }
    plain_tried = true;  // the solver's check of the same set would fail alike: start it cold
  }
  // The rows the unconstrained optimum violates go to the solver first, then the screened ones.
  hz.positions(x0_cache, Uunc, X);
  add_violated(Uunc, false);
  select_near(Xlin);
  if (relaxed_first) {
    if (relaxed_screened()) {
      if (!certified && slacks_zero()) {
        status = StepStatus::kOptimal;
        return true;
      }
      status = StepStatus::kRelaxed;
      if (certified || certify_by_multipliers()) return true;
      if (certify_by_cells()) return true;
      U_keep = U;
      xq_keep = xq;
      X_keep = X;
      if (solve_screened(false, true, iterations)) {
        status = StepStatus::kOptimal;
        return true;
      }
      U = U_keep;
      xq = xq_keep;
      X = X_keep;
      return true;
    }
    if (certified) return false;
  }
  guess_pending = !plain_tried && plain_guess_available(kPlainGuessMin);
  if (solve_screened(false, true, iterations)) {
    status = StepStatus::kOptimal;
    return true;
  }
  status = StepStatus::kRelaxed;
  return relaxed_screened();
}

void Controller::Impl::emit(double time, bool relaxed, const char* status) {
  if (!sink) return;
  const int nq = relaxed ? n + n_slots : n;
  QpView v{model.agent_id,
           static_cast<std::int64_t>(std::llround(time / T)),
           relaxed ? Eigen::Ref<const Eigen::MatrixXd>(Hq.topLeftCorner(nq, nq)) : Eigen::Ref<const Eigen::MatrixXd>(H),
           relaxed ? Eigen::Ref<const Eigen::VectorXd>(fq.head(nq)) : Eigen::Ref<const Eigen::VectorXd>(f),
           relaxed ? Eigen::Ref<const Eigen::VectorXd>(lbq.head(nq)) : Eigen::Ref<const Eigen::VectorXd>(lb),
           relaxed ? Eigen::Ref<const Eigen::VectorXd>(ubq.head(nq)) : Eigen::Ref<const Eigen::VectorXd>(ub),
           compact_rows(nq),
           bq.head(m_sel),
           relaxed ? Eigen::Ref<const Eigen::VectorXd>(xq.head(nq)) : Eigen::Ref<const Eigen::VectorXd>(U),
           status};
  sink->on_qp(v);
}

}  // namespace fmpc
