// Workspace box (Sec. 4.3): hard plane rows on every predicted position, never relaxed (the
// relaxation policy in rows.cpp gives their group no slack).
#include "impl.hpp"

#include <algorithm>

namespace fmpc {

using namespace controller;

// So that a wall is never traded for a slack of the collision or connectivity rows (the paper
// formulation's closed loop used to leave the box so, docs/controller.md "Workspace box"), each
// bound is widened around one input sequence that the velocity box allows, per axis: towards the
// box at full speed, stopping on its face, the last free input (held to Hp, Eq. A.3) chosen so
// that the held steps end on the face (plans that end at rest, robust: no held steps). Inside the box that sequence is u = 0 and the rows are the
// box itself; outside they demand the way back; and the sequence holds every workspace row, so
// these rows never make the plain or relaxed QP infeasible, however far outside x0 is and however
// long the held tail.
void Controller::Impl::workspace_rows() {
  Eigen::Vector3d p = x0_cache, u = Eigen::Vector3d::Zero();  // the sequence's position and input
  for (int t = 0; t < hp; ++t)
    for (int a = 0; a < 3; ++a) {
      const double lo_box = s.workspace.min(a), hi_box = s.workspace.max(a);
      if (t < hu) {
        const int held = t == hu - 1 && !hz.rest ? hp - hu + 1 : 1;  // steps this input is applied for
        const double target = std::clamp(p(a), lo_box, hi_box);
        u(a) = std::clamp((target - p(a)) / (T * held), s.velocity_min(a), s.velocity_max(a));
      }
      if (!hz.rest || t < hu) p(a) += T * u(a);  // a plan that ends at rest stops after Hu
      const double hi = p(a) > hi_box ? p(a) + kReachMargin : hi_box;
      const double lo = p(a) < lo_box ? p(a) - kReachMargin : lo_box;
      add_plane_row(t, model.workspace_group, RowKind::kWorkspace, Eigen::Vector3d::Unit(a), hi);
      add_plane_row(t, model.workspace_group, RowKind::kWorkspace, -Eigen::Vector3d::Unit(a), -lo);
    }
}

}  // namespace fmpc
