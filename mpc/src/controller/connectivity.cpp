// Connectivity with a graph neighbour: in the per-step form (robust), the own predicted position
// at every step inside a polytope of kNormals faces inscribed in the ball of radius
// (E - margin) / 2 around the midpoint of both CURRENT positions (face offset h = Model::face_offset);
// in the averaged form Eq. 29 (averaged.cpp). Plus the link's soft term.
#include "impl.hpp"

#include <algorithm>

namespace fmpc {

using namespace controller;

bool Controller::Impl::connectivity_pair(const Other& o, int group) {
  const auto& con = s.connectivity;
  const Eigen::Vector3d& x0 = x0_cache;
  const double E = con.max_distance;
  const double eps_con = std::min(0.1 * s.collision.safety_distance, 0.5 * con.soft_range);
  const Eigen::Vector3d full = Eigen::Vector3d::Ones();
  Eigen::Vector3d towards = o.now - x0;
  if (towards.norm() < 1e-9) towards = Eigen::Vector3d::UnitX();
  towards.normalize();
  if (con.form == DistanceForm::kAveraged) {
    for (int t = 0; t < hp; ++t) e0.col(t) = x0 - o.Y.col(t);
    averaged_pair(terms::Limit::kConnectivity, group, full, E, con.gain, con.soft_range, eps_con, model.con_soft,
                  model.con_hard, E);
    return false;
  }
  if (model.con_soft) {
    if (o.has_plan) {
      per_step_soft(terms::Limit::kConnectivity, o.Y, full, E, con.gain, con.soft_range, eps_con, -towards);
    } else {
      for (int t = 0; t < hp; ++t) scratch3.col(t) = o.now;
      per_step_soft(terms::Limit::kConnectivity, scratch3, full, E, con.gain, con.soft_range, eps_con, -towards);
    }
  }
  if (model.con_hard) {
    for (int t = 0; t < hp && n_conn < static_cast<int>(conn.size()); ++t) {
      ConnBlock& b = conn[n_conn++];
      b.t = t;
      b.group = group;
      // Centre: the midpoint of both CURRENT positions (a centre moving with the previous
      // plans would drag a quadcopter pinned on its face along with them).
      b.center = 0.5 * (x0 + o.now);
    }
  }
  return model.con_soft;
}

// Face index = block * kNormals + k: n_k'(x(t+1) - center) <= h, violation at the positions in X.
double Controller::Impl::face_value(int index, const NormalSet& normal_set) const {
  const ConnBlock& b = conn[index / kNormals];
  return normal_set.n[index % kNormals].dot(X.col(b.t) - b.center) - model.face_offset;
}

double Controller::Impl::face_normal(int index, double* a) const {
  const ConnBlock& b = conn[index / kNormals];
  const Eigen::Vector3d& nk = normals().n[index % kNormals];
  const double h = model.face_offset;
  model.position_row(b.t, nk, a);
  return h + nk.dot(b.center) - nk.dot(x0_cache);
}

// Inside the inscribed ball every face holds; outside it only the most violated face of a block
// joins per pass (its neighbours usually follow).
int Controller::Impl::check_faces(bool relaxed, bool dry) {
  const NormalSet& ns = normals();
  const double h = model.face_offset;
  int violated = 0;
  for (int bi = 0; bi < n_conn; ++bi) {
    const ConnBlock& b = conn[bi];
    if ((X.col(b.t) - b.center).norm() <= h) continue;
    int worst = -1;
    double worst_value = 0.0;
    for (int k = 0; k < kNormals; ++k) {
      if (conn_in[bi * kNormals + k]) continue;
      const double v = face_value(bi * kNormals + k, ns) - allowed(b.group, relaxed);
      if (v > worst_value) {
        worst_value = v;
        worst = k;
      }
    }
    if (worst >= 0) {
      if (dry) return 1;
      violated += select(RowKind::kFace, bi * kNormals + worst, b.group);
    }
  }
  return violated;
}

// Screening: the face nearest to activity of each block within kScreenFaces of it.
void Controller::Impl::screen_faces() {
  const NormalSet& ns = normals();
  const double h = model.face_offset;
  for (int bi = 0; bi < n_conn; ++bi) {
    const ConnBlock& b = conn[bi];
    if ((X.col(b.t) - b.center).norm() <= h - kScreenFaces) continue;
    int best = -1;
    double best_value = -kScreenFaces;
    for (int k = 0; k < kNormals; ++k) {
      const double v = face_value(bi * kNormals + k, ns);
      if (v > best_value) {
        best_value = v;
        best = k;
      }
    }
    if (best >= 0) select(RowKind::kFace, bi * kNormals + best, b.group);
  }
}

void Controller::Impl::remembered_faces(double tol, qp::RowVisitor& visit) const {
  const NormalSet& ns = normals();
  const double h = model.face_offset;
  for (int bi = 0; bi < n_conn; ++bi) {
    const ConnBlock& b = conn[bi];
    if ((X.col(b.t) - b.center).norm() <= h) continue;
    int worst = -1;
    double worst_value = tol * (1.0 + h);
    for (int k = 0; k < kNormals; ++k) {
      const double v = face_value(bi * kNormals + k, ns);
      if (v > worst_value) {
        worst_value = v;
        worst = k;
      }
    }
    if (worst >= 0) visit(row_id(RowKind::kFace, bi * kNormals + worst));
  }
}

}  // namespace fmpc
