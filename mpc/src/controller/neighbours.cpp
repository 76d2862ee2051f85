// What a step knows of the others and where it wants to be: neighbour predictions (Eq. 13,
// shifted shared plans, static neighbours of Sec. 4.1.1), the reference (Eq. 11-17 or Eq. 33),
// the adaptive weight (Eq. 34), the right-hand rule, and the cost's H and f (A.9-A.10).
#include "impl.hpp"

#include <algorithm>
#include <cmath>

namespace fmpc {

using namespace controller;

// The index in `others` of quadcopter `id` known this step, or -1: graph neighbours through
// their index (O(log |N_i|)), others by a scan of the few non-neighbours.
int Controller::Impl::known_other(std::int32_t id) const {
  const int nb = model.neighbour_of(id);
  if (nb >= 0) return other_of_neighbour[nb];
  for (int o : non_neighbours)
    if (others[o].id == id) return o;
  return -1;
}

// Neighbour predictions: Eq. 13 (first_input), shifted shared plans (plan), static (Sec. 4.1.1).
// Robust (issue 13): a plan older than the previous step is not trusted (the sender is predicted
// at rest where it is), an old message's position is replaced by a sensed one when there is one
// and is never extrapolated along its plan, and plans end at rest after their last entry.
void Controller::Impl::gather(const StepInput& in) {
  n_others = 0;
  std::fill(other_of_neighbour.begin(), other_of_neighbour.end(), -1);
  non_neighbours.clear();
  const int cap = static_cast<int>(others.size());
  const bool distributed = s.architecture == Architecture::kDistributed;
  const bool robust = model.robust_safety;
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  for (const AgentMessage& msg : in.messages) {
    if (msg.id == model.agent_id || n_others >= cap) continue;
    if (known_other(msg.id) >= 0) continue;  // a duplicate: the first one counts
    Other& o = others[n_others];
    o.id = msg.id;
    o.neighbour = model.neighbour_of(msg.id);
    o.sensed = false;
    o.stale = msg.stamp < in.time - 1e-9;
    o.position_stamp = msg.stamp;
    const int len = std::clamp<int>(msg.plan_length, 0, kMaxHorizon);
    o.has_plan = distributed && len > 0 && !(robust && msg.plan_stamp < in.time - T - 1e-9);
    o.plan_stamp = msg.plan_stamp;
    auto plan_at = [&](long idx) -> const Eigen::Vector3d& {
      if (hz.rest && idx >= len) return zero;  // the plan ends at rest
      return msg.plan[std::clamp<long>(idx, 0, len - 1)];
    };
    // Position now: extrapolate a stale position along the plan (not in the robust formulation).
    o.now = msg.position;
    if (!robust && len > 0 && msg.stamp < in.time - 1e-9) {
      const long stale = std::lround((in.time - msg.stamp) / T);
      const long offset = std::lround((msg.stamp - msg.plan_stamp) / T);
      for (long k = 0; k < stale; ++k) o.now += T * plan_at(offset + k);
    }
    if (!o.now.allFinite()) continue;
    if (o.has_plan && s.neighbour_prediction == NeighbourPrediction::kPlan) {
      const long shift = std::lround((in.time - msg.plan_stamp) / T);
      Eigen::Vector3d x = o.now;
      for (int t = 0; t < hp; ++t) {
        x += T * plan_at(shift + t);
        o.Y.col(t) = x;
      }
    } else if (o.has_plan) {
      // Eq. 13: the latest received first input u_j*(k-1|k-1) held over the horizon.
      for (int t = 0; t < hp; ++t) o.Y.col(t) = o.now + (t + 1) * T * msg.plan[0];
    } else {
      for (int t = 0; t < hp; ++t) o.Y.col(t) = o.now;  // Sec. 4.1.1: static neighbour
    }
    if (!o.Y.allFinite()) continue;
    o.avoid = model.plane_distance(o.now, in.position) <= s.collision.sensing_radius;
    if (o.neighbour >= 0) other_of_neighbour[o.neighbour] = n_others;
    else non_neighbours.push_back(n_others);
    ++n_others;
  }
  for (const SensedAgent& a : in.sensed) {
    if (a.id == model.agent_id || !a.position.allFinite()) continue;
    const int k = known_other(a.id);
    if (k >= 0) {
      Other& o = others[k];
      o.sensed = true;
      if (robust && o.stale) {  // an old message: where it is now comes from sensing
        o.now = a.position;
        o.position_stamp = in.time;
        o.has_plan = false;
        for (int t = 0; t < hp; ++t) o.Y.col(t) = a.position;
        o.avoid = model.plane_distance(o.now, in.position) <= s.collision.sensing_radius;
      }
      continue;
    }
    if (n_others >= cap) continue;
    if (model.plane_distance(a.position, in.position) > s.collision.sensing_radius) continue;
    non_neighbours.push_back(n_others);
    Other& o = others[n_others++];
    o.id = a.id;
    o.neighbour = -1;
    o.has_plan = false;
    o.avoid = true;
    o.sensed = true;
    o.stale = false;
    o.position_stamp = in.time;
    o.now = a.position;
    for (int t = 0; t < hp; ++t) o.Y.col(t) = a.position;
  }
  if (robust) cap_avoided(in.position);
}

namespace {
// Whether `leader` is a virtual leader this step can use: a positive gain and Hp + 1 finite
// positions (anything else is no leader: the reference stays Eq. 11).
bool usable_leader(const LeaderInput& leader, int hp) {
  if (!(leader.gain > 0.0) || !std::isfinite(leader.gain) || static_cast<int>(leader.path.size()) != hp + 1) return false;
  for (const Eigen::Vector3d& p : leader.path)
    if (!p.allFinite()) return false;
  return true;
}
}  // namespace

double Controller::Impl::reference_and_cost(const StepInput& in, const Eigen::Vector3d& x0) {
  // Reference: Eq. 11-17 (dynamic) or Eq. 33 (predefined); w = constant part of z_i - r_i.
  const Eigen::Vector3d zi = x0 - formation.displacement;  // Eq. 2
  const bool led = usable_leader(in.leader, hp);  // informed of a virtual leader (issue 14)
  int N = 0;
  Eigen::Vector3d sum_now = Eigen::Vector3d::Zero();
  sumZ.setZero();
  for (int i = 0; i < n_others; ++i) {
    const Other& o = others[i];
    if (o.neighbour < 0) continue;
    const Eigen::Vector3d& dj = formation.neighbours[o.neighbour].displacement;
    for (int t = 0; t < hp; ++t) sumZ.col(t) += o.Y.col(t) - dj;  // z_j = x_j - d_j (Eq. 21)
    if (led && !o.has_plan)  // issue 14: a neighbour without a plan is predicted to fly with the leader
      for (int t = 0; t < hp; ++t) sumZ.col(t) += in.leader.path[t + 1] - in.leader.path[0];
    sum_now += o.now - dj;
    ++N;
  }
  double alpha;
  Eigen::Vector3d ref_now;
  if (s.reference == ReferenceKind::kDynamic && led) {
    // Eq. 11 extended (issue 14): the leader L as one more member of the average with weight g,
    // r_i(k+t) = (sum_{j in N_i and i} z_j(k+t) + g L(k+t)) / (N + 1 + g); its future positions
    // are the feed-forward that lets the reference move with a moving leader. Eq. 16-17 then read
    // z_i - r_i = ((N+g)/(N+1+g)) (P_X z_i + P_U U) - (sum_j z_j + g L)/(N+1+g).
    const double g = in.leader.gain, den = N + 1.0 + g;
    alpha = (N + g) / den;
    for (int t = 0; t < hp; ++t) w.col(t) = alpha * zi - (sumZ.col(t) + g * in.leader.path[t + 1]) / den;
    ref_now = (zi + sum_now + g * in.leader.path[0]) / den;
  } else if (s.reference == ReferenceKind::kDynamic) {
    // Eq. 16-17: R = Q + S U with S = P_U/(N+1), so z_i - r_i = (N/(N+1)) (P_X z_i + P_U U) - sum_j z_j/(N+1).
    alpha = static_cast<double>(N) / (N + 1);
    for (int t = 0; t < hp; ++t) w.col(t) = alpha * zi - sumZ.col(t) / (N + 1);
    ref_now = (zi + sum_now) / (N + 1);
  } else {
    // Eq. 33 reference, S = 0 (A.6-A.7); with a leader, Eq. 33 extended (predefined_references).
    alpha = 1.0;
    const auto& R = formation.predefined_reference;
    const long k = std::max(0L, std::lround(in.time / T));
    const long last = static_cast<long>(R.size()) - 1;
    for (int t = 0; t < hp; ++t) w.col(t) = zi - R[std::min(k + t + 1, last)];
    ref_now = R[std::min(k, last)];
  }
  const double e = (zi - ref_now).norm();
  // Eq. 34: adaptive consensus weight.
  double lambda = s.consensus_weight.max;
  if (s.consensus_weight.min != s.consensus_weight.max) {
    const double er = s.consensus_weight.error_threshold;
    lambda = e < er ? s.consensus_weight.max - (s.consensus_weight.max - s.consensus_weight.min) / er * e
                    : s.consensus_weight.min;
  }
  // Right-hand-rule deadlock breaking (robust): shift the reference to the right of the way to it.
  if (s.deadlock.enabled) {
    double dmin = kInf;
    for (int i = 0; i < n_others; ++i)
      if (others[i].avoid) dmin = std::min(dmin, model.plane_distance(others[i].now, x0));
    if (dmin < s.collision.safety_distance + s.deadlock.activation_range && e > s.deadlock.error_threshold) {
      const Eigen::Vector3d v = ref_now - zi;
      const Eigen::Vector3d shift = s.deadlock.shift * Eigen::Vector3d(v.y(), -v.x(), 0.0);
      w.colwise() -= shift;
    }
  }
  // A.9-A.10 with the Kronecker structure: H = 2 (lambda alpha^2 T^2 G (x) I3 + gamma I),
  // f = 2 lambda alpha P_U' Lambda_1 w.
  const double kc = 2.0 * lambda * alpha * alpha * T * T;
  H.noalias() = kc * model.G_kron;  // entry by entry kc G(a, b) on the blocks' diagonals, 0 elsewhere
  H.diagonal().array() += 2.0 * std::max(s.control_weight, 1e-8);
  for (int t = 0; t < hp; ++t) scratch3.col(t) = model.weight_mask(t) * w.col(t);
  hz.transpose_apply(scratch3, f, 2.0 * lambda * alpha, false);
  if (led) {
    // Issue 14: the reference's velocity fed forward, gamma |u(k+s) - v(s)|^2 instead of gamma
    // |u(k+s)|^2 (f -= 2 gamma v) for an informed quadcopter: v(s) = (L(k+s+1) - L(k+s)) / T, the
    // leader's (dynamic reference), or Eq. 33's own (predefined). Flying with the leader then
    // costs no input, so a moving leader is tracked without the lag gamma |u|^2 leaves.
    const double g2 = 2.0 * std::max(s.control_weight, 1e-8) / T;
    const auto& R = formation.predefined_reference;
    const long k = std::max(0L, std::lround(in.time / T));
    const long last = static_cast<long>(R.size()) - 1;
    for (int a = 0; a < hu; ++a) {
      const Eigen::Vector3d step = s.reference == ReferenceKind::kDynamic
                                       ? Eigen::Vector3d(in.leader.path[a + 1] - in.leader.path[a])
                                       : Eigen::Vector3d(R[std::min(k + a + 1, last)] - R[std::min(k + a, last)]);
      f.segment<3>(3 * a) -= g2 * step;
    }
  }
  return kc;
}

}  // namespace fmpc
