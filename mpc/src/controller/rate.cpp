// Input-rate (acceleration) rows (issue 5): a_min T <= u(k+s) - u(k+s-1) <= a_max T per axis,
// s = 0..Hu-1, as rows on U; only finite bounds give rows; u(k-1) (the command applied last
// step) enters the right-hand side of the s = 0 rows. Fixed at setup (Model::rate).
#include "impl.hpp"

#include <algorithm>
#include <cmath>

namespace fmpc::controller {

std::vector<RateRow> rate_rows(const ControllerSettings& s) {
  std::vector<RateRow> rate;
  if (!s.rate_limited()) return rate;
  const double T = s.period;
  for (int k = 0; k < s.control_horizon; ++k)
    for (int a = 0; a < 3; ++a) {
      const int var = 3 * k + a, prev = k == 0 ? -1 : 3 * (k - 1) + a;
      if (std::isfinite(s.acceleration_max(a))) rate.push_back(RateRow{var, prev, a, 1.0, s.acceleration_max(a) * T});
      if (std::isfinite(s.acceleration_min(a))) rate.push_back(RateRow{var, prev, a, -1.0, -s.acceleration_min(a) * T});
    }
  return rate;
}

}  // namespace fmpc::controller

namespace fmpc {

using namespace controller;

double Controller::Impl::rate_value(int index, const VecRef& Uv) const {
  const RateRow& r = model.rate[index];
  return r.sign * (Uv(r.var) - (r.prev >= 0 ? Uv(r.prev) : u_prev(r.axis))) - r.b;
}

double Controller::Impl::rate_normal(int index, double* a) const {
  const RateRow& row = model.rate[index];
  std::fill(a, a + n, 0.0);
  a[row.var] = row.sign;
  if (row.prev >= 0) a[row.prev] = -row.sign;
  return row.b + (row.prev >= 0 ? 0.0 : row.sign * u_prev(row.axis));
}

int Controller::Impl::check_rate(const VecRef& Uv, bool relaxed, bool dry) {
  int violated = 0;
  for (int i = 0; i < static_cast<int>(model.rate.size()); ++i) {
    if (rate_in[i] || !(rate_value(i, Uv) > allowed(model.rate_group, relaxed))) continue;
    if (dry) return 1;
    violated += select(RowKind::kRate, i, model.rate_group);
  }
  return violated;
}

// Screening at the shifted previous plan: rows within kScreenRate of their bound.
void Controller::Impl::screen_rate() {
  for (int i = 0; i < static_cast<int>(model.rate.size()); ++i)
    if (rate_value(i, Ulin) > -kScreenRate * model.rate[i].b) select(RowKind::kRate, i, model.rate_group);
}

void Controller::Impl::remembered_rate(const VecRef& Uv, double tol, qp::RowVisitor& visit) const {
  for (int i = 0; i < static_cast<int>(model.rate.size()); ++i)
    if (rate_value(i, Uv) > tol * (1.0 + std::abs(model.rate[i].b))) visit(row_id(RowKind::kRate, i));
}

// Fallback plans: clip each input into the rate band around the previous one (and the box;
// the intersection is never empty because the previous input lies in the box).
void Controller::Impl::rate_project(Eigen::Ref<Eigen::VectorXd> Uv) const {
  if (model.rate.empty()) return;
  for (int k = 0; k < hu; ++k)
    for (int a = 0; a < 3; ++a) {
      const double prev = k == 0 ? u_prev(a) : Uv(3 * (k - 1) + a);
      double v = std::clamp(Uv(3 * k + a), prev + s.acceleration_min(a) * T, prev + s.acceleration_max(a) * T);
      Uv(3 * k + a) = std::clamp(v, lb(3 * k + a), ub(3 * k + a));
    }
}

}  // namespace fmpc
