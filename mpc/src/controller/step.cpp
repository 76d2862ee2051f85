// One control step as named stages (docs/controller.md): plans -> neighbours -> reference and
// cost -> rows and soft terms -> unconstrained optimum -> (fast path | reference path) ->
// fallback -> outputs. Also the public Controller API.
#include "impl.hpp"

#include <fmpc/qp/cholesky.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace fmpc {

using namespace controller;

const char* to_string(StepStatus s) {
  switch (s) {
    case StepStatus::kOptimal: return "optimal";
    case StepStatus::kRelaxed: return "relaxed";
    case StepStatus::kFallback: return "fallback";
  }
  return "?";
}

Controller::Controller(const ControllerSettings& settings, const FormationData& formation) {
  settings.validate();
  validate_formation(settings, formation);
  impl_ = std::make_unique<Impl>(settings, formation);
}
Controller::~Controller() = default;
Controller::Controller(Controller&&) noexcept = default;
Controller& Controller::operator=(Controller&&) noexcept = default;

const StepOutput& Controller::step(const StepInput& in) {
  Impl& m = *impl_;
  const auto t_start = std::chrono::steady_clock::now();
  m.clear_selection();
  int iterations = 0;
  StepStatus status = StepStatus::kOptimal;
  bool solved = false;
  const bool finite_input = in.position.allFinite() && std::isfinite(in.time);
  const Eigen::Vector3d x0 = finite_input ? in.position : Eigen::Vector3d::Zero();
  m.begin_step(in, x0);
  if (finite_input) {
    m.gather(in);
    const double kc = m.reference_and_cost(in, x0);
    m.build_rows_and_soft(in, x0);
    if (m.unconstrained_optimum(kc)) {
      if (!m.s.fast_path) solved = m.solve_reference_path(iterations, status);
      else if (m.unconstrained_feasible()) solved = true;
      else solved = m.solve_fast(iterations, status);
    }
  }
  if (solved && m.model.robust_safety && finite_input && !m.first_input_keeps_cells(x0)) solved = false;
  if (!solved || !m.U.allFinite()) {
    status = StepStatus::kFallback;
    if (m.model.robust_safety && finite_input)
      m.safe_fallback(x0, m.Uunc.allFinite() && m.factor_ok ? Eigen::Vector3d(m.Uunc.head<3>()) : Eigen::Vector3d::Zero());
    else
      m.fallback(x0);
  }
  m.publish(in, status, iterations);
  m.out.solve_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t_start).count();
  return m.out;
}

// Plans keyed by stamp: a later time promotes the last plan to `committed`; the linearisation
// (Ulin, Xlin) is the committed plan shifted to now, Xlin_cur our plan of this very time (second pass).
void Controller::Impl::begin_step(const StepInput& in, const Eigen::Vector3d& x0) {
  x0_cache = x0;
  if (current.valid && current.stamp < in.time - 1e-9) {
    committed.valid = true;
    committed.stamp = current.stamp;
    committed.U = current.U;
  }
  auto shifted = [&](const PlanSlot& slot, Eigen::Ref<Eigen::VectorXd> dst) {
    if (!slot.valid) {
      dst.setZero();
      return;
    }
    const long shift = std::max(0L, std::lround((in.time - slot.stamp) / T));
    for (int k = 0; k < hu; ++k)  // the last input held, or (robust) at rest after the plan
      dst.segment<3>(3 * k) = hz.rest && k + shift >= hu ? Eigen::Vector3d::Zero()
                                                        : Eigen::Vector3d(slot.U.segment<3>(3 * std::min<long>(k + shift, hu - 1)));
  };
  shifted(committed, Ulin);
  // u(k-1) for the rate rows: the first input of the committed plan (the command applied at the
  // previous step); zero before the first plan (the quadcopters start at rest).
  u_prev = committed.valid ? Eigen::Vector3d(committed.U.head<3>()) : Eigen::Vector3d::Zero();
  hz.positions(x0, Ulin, Xlin);
  if (current.valid && std::abs(current.stamp - in.time) < 1e-9) {
    shifted(current, Ulin_cur);
    hz.positions(x0, Ulin_cur, Xlin_cur);
  } else {
    Xlin_cur = Xlin;
  }
}

// Unconstrained optimum (A.12 when there is no soft term) by Cholesky. Without a soft term H is a
// pure function of kc (G, T and gamma are constant): when kc is the one of the last
// factorisation, which had no soft term either, H is bit for bit that matrix and its factor is
// kept (hard-constraint runs and quadcopters far from everyone: most steps). False: no factor
// (H not positive definite) or a non-finite f: the step falls back.
bool Controller::Impl::unconstrained_optimum(double kc) {
  if (!(llt_plain && !h_soft && kc == llt_kc)) {
    factor_ok = qp::dense::cholesky(H.data(), n, Lh.data(), n, n, Lh_inv.data());
    llt_plain = !h_soft && factor_ok;
    llt_kc = kc;
  }
  if (!factor_ok || !f.allFinite()) return false;
  Uunc = -f;
  qp::dense::forward(Lh.data(), n, Lh_inv.data(), n, Uunc.data());
  qp::dense::backward(Lh.data(), n, Lh_inv.data(), n, Uunc.data());
  return true;
}

// The fast path's first test: the unconstrained optimum within the velocity bounds and every
// hard row; then it is the answer (the solver is not called).
bool Controller::Impl::unconstrained_feasible() {
  hz.positions(x0_cache, Uunc, X);
  bool in_bounds = true;
  for (int i = 0; i < n; ++i) in_bounds &= Uunc(i) >= lb(i) - 1e-12 && Uunc(i) <= ub(i) + 1e-12;
  if (!(in_bounds && !any_violated(Uunc) && Uunc.allFinite())) return false;
  U = Uunc;
  return true;
}

// Reference path (fast_path = false): every row, the plain QP, and if it has no solution the
// relaxed one.
bool Controller::Impl::solve_reference_path(int& iterations, StepStatus& status) {
  select_all();
  if (solve_screened(false, false, iterations)) return true;
  if (!solve_screened(true, false, iterations)) return false;
  status = StepStatus::kRelaxed;
  return true;
}

// Fallback: the shifted previous plan at half speed, within the bounds (and the rate band).
void Controller::Impl::fallback(const Eigen::Vector3d& x0) {
  U = (0.5 * Ulin).cwiseMax(lb).cwiseMin(ub);
  if (!U.allFinite()) U.setZero();
  rate_project(U);
  hz.positions(x0, U, X);
}

void Controller::Impl::publish(const StepInput& in, StepStatus status, int iterations) {
  U = U.cwiseMax(lb).cwiseMin(ub);  // solver tolerance: stay inside the bounds exactly
  for (int k = 0; k < hu; ++k) plan_out[k] = U.segment<3>(3 * k);
  for (int t = 0; t < hp; ++t) predicted_out[t] = X.col(t);
  current.valid = true;
  current.stamp = in.time;
  current.U = U;
  out.command = plan_out[0];
  out.plan = plan_out;
  out.predicted = predicted_out;
  out.status = status;
  out.iterations = iterations;
  out.constraints = m_sel;
  emit(in.time, relaxed_active && status == StepStatus::kRelaxed, to_string(status));
}

AgentMessage Controller::message(const StepInput& in) const {
  AgentMessage msg;
  msg.id = impl_->model.fm.id;
  msg.stamp = in.time;
  msg.position = in.position;
  msg.plan_stamp = impl_->current.valid ? impl_->current.stamp : in.time;
  msg.plan_length = impl_->s.architecture == Architecture::kDistributed ? impl_->hu : 0;
  for (int k = 0; k < msg.plan_length; ++k) msg.plan[k] = impl_->plan_out[k];
  return msg;
}

void Controller::set_qp_sink(QpSink* sink) { impl_->sink = sink; }
const ControllerSettings& Controller::settings() const { return impl_->s; }
const FormationData& Controller::formation() const { return impl_->formation; }

bool Controller::set_displacements(const Eigen::Vector3d& own, std::span<const Eigen::Vector3d> neighbours) {
  FormationData& f = impl_->formation;
  if (neighbours.size() != f.neighbours.size() || !own.allFinite()) return false;
  for (const Eigen::Vector3d& d : neighbours)
    if (!d.allFinite()) return false;
  f.displacement = own;
  for (size_t a = 0; a < neighbours.size(); ++a) f.neighbours[a].displacement = neighbours[a];
  return true;
}

bool Controller::set_predefined_reference(std::span<const Eigen::Vector3d> reference) {
  std::vector<Eigen::Vector3d>& r = impl_->formation.predefined_reference;
  if (reference.size() != r.size()) return false;
  for (const Eigen::Vector3d& p : reference)
    if (!p.allFinite()) return false;
  std::copy(reference.begin(), reference.end(), r.begin());
  return true;
}

// Eq. 33: r_i(k+1) = r_i(k) + Tr sum_j a_ij (r_j(k) - r_i(k)), Euler at Tr, sampled every T;
// with a virtual leader (issue 14) + Tr (g_i (L(t) - r_i(k)) + L'(t)) for the informed, L linear
// between the control steps.
std::vector<std::vector<Eigen::Vector3d>> predefined_references(const Eigen::MatrixXi& adjacency,
                                                                const std::vector<Eigen::Vector3d>& z0,
                                                                double period, double euler_step, int steps,
                                                                std::span<const Eigen::Vector3d> leader,
                                                                std::span<const double> gains) {
  const int n = static_cast<int>(z0.size());
  if (adjacency.rows() != n || adjacency.cols() != n)
    throw std::invalid_argument("predefined_references: adjacency is " + std::to_string(adjacency.rows()) + " x " +
                                std::to_string(adjacency.cols()) + ", expected " + std::to_string(n) + " x " + std::to_string(n));
  if (!(period > 0.0) || !(euler_step > 0.0) || steps < 0)
    throw std::invalid_argument("predefined_references: period, euler_step must be > 0 and steps >= 0");
  const bool led = !leader.empty();
  if (led && (static_cast<int>(leader.size()) != steps + 1 || static_cast<int>(gains.size()) != n))
    throw std::invalid_argument("predefined_references: a leader needs steps + 1 = " + std::to_string(steps + 1) +
                                " positions (got " + std::to_string(leader.size()) + ") and " + std::to_string(n) +
                                " gains (got " + std::to_string(gains.size()) + ")");
  const long sub = std::max(1L, std::lround(period / euler_step));
  const double h = period / sub;
  std::vector<std::vector<Eigen::Vector3d>> r(n, std::vector<Eigen::Vector3d>(steps + 1));
  std::vector<Eigen::Vector3d> cur = z0, next(n);
  for (int i = 0; i < n; ++i) r[i][0] = cur[i];
  for (int k = 1; k <= steps; ++k) {
    for (long e = 0; e < sub; ++e) {
      // The leader at the substep's start, between L((k-1) T) and L(k T).
      const double a = static_cast<double>(e) / static_cast<double>(sub);
      const Eigen::Vector3d L = led ? Eigen::Vector3d((1.0 - a) * leader[k - 1] + a * leader[k]) : Eigen::Vector3d::Zero();
      for (int i = 0; i < n; ++i) {
        Eigen::Vector3d u = Eigen::Vector3d::Zero();
        for (int j = 0; j < n; ++j)
          if (adjacency(i, j) != 0 && j != i) u += cur[j] - cur[i];  // Eq. 4
        // Eq. 33 extended: towards the leader, and (informed) with its velocity fed forward, so
        // that a moving leader is followed without the lag |L'|/g.
        if (led && gains[i] > 0.0) u += gains[i] * (L - cur[i]) + (leader[k] - leader[k - 1]) / period;
        next[i] = cur[i] + h * u;
      }
      cur.swap(next);
    }
    for (int i = 0; i < n; ++i) r[i][k] = cur[i];
  }
  return r;
}

}  // namespace fmpc
