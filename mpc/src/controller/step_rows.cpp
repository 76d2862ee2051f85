// Plane rows a' x(k+t+1|k) <= b on one predicted position: what the separation, obstacle and
// workspace families build (separation.cpp, obstacle.cpp, workspace.cpp). Their value, dense
// normal, check and screening are one and the same, here.
#include "impl.hpp"

#include <cmath>

namespace fmpc {

using namespace controller;

//! Violation at the positions in X.
double Controller::Impl::plane_value(int index) const {
  const StepRow& r = rows[index];
  return r.a.dot(X.col(r.t)) - r.b;
}

double Controller::Impl::plane_normal(int index, double* a) const {
  const StepRow& row = rows[index];
  model.position_row(row.t, row.a, a);
  return row.b - row.a.dot(x0_cache);
}

int Controller::Impl::check_plane_rows(bool relaxed, bool dry) {
  int violated = 0;
  for (int i = 0; i < n_rows; ++i) {
    if (step_in[i] || !(plane_value(i) > allowed(rows[i].group, relaxed))) continue;
    if (dry) return 1;
    violated += select(rows[i].kind, i, rows[i].group);
  }
  return violated;
}

// Rows within kScreenDistance of activity at the linearisation.
void Controller::Impl::screen_plane_rows() {
  for (int i = 0; i < n_rows; ++i)
    if (plane_value(i) > -kScreenDistance) select(rows[i].kind, i, rows[i].group);
}

void Controller::Impl::remembered_plane_rows(double tol, qp::RowVisitor& visit) const {
  for (int i = 0; i < n_rows; ++i)
    if (plane_value(i) > tol * (1.0 + std::abs(rows[i].b))) visit(row_id(rows[i].kind, i));
}

}  // namespace fmpc
