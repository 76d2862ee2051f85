// Building blocks of the QP: prediction (Eq. 8, A.3-A.4), potentials (Eq. 26, 30 and the robust
// fading ones) and their convexified quadratic models (Eq. 27-28, 31-32). See docs/controller.md.
#include <fmpc/mpc/terms.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace fmpc::terms {

Horizon::Horizon(int prediction_horizon, int control_horizon, double T, bool at_rest)
    : hp(prediction_horizon), hu(control_horizon), period(T),
      lhat(Eigen::MatrixXd::Zero(prediction_horizon, control_horizon)), rest(at_rest) {
  // Eq. A.4 with A = I3, B = T I3: entry (t, s) counts the steps q <= t that apply u_s, the
  // input being held after Hu (u'(k+q) = u(k+Hu-1) for q >= Hu-1, Eq. 8).
  for (int t = 0; t < hp; ++t)
    for (int q = 0; q <= t; ++q)
      if (!rest || q < hu) lhat(t, std::min(q, hu - 1)) += 1.0;
  ltl = lhat.transpose() * lhat;
}

void Horizon::positions(const Eigen::Vector3d& x0, const Eigen::Ref<const Eigen::VectorXd>& U,
                        Eigen::Ref<Eigen::Matrix3Xd> X) const {
  // Eq. A.3 evaluated by its recursion (Eq. 8): x(k+t+1) = x(k+t) + T u'(k+t).
  Eigen::Vector3d x = x0;
  for (int t = 0; t < hp; ++t) {
    if (!rest || t < hu) x += period * U.segment<3>(3 * std::min(t, hu - 1));
    X.col(t) = x;
  }
}

void Horizon::transpose_apply(const Eigen::Ref<const Eigen::Matrix3Xd>& v, Eigen::Ref<Eigen::VectorXd> out,
                              double scale, bool accumulate) const {
  // P_U' v = T sum_t Lhat(t, s) v_t: suffix sums for s < Hu-1, weighted (t-Hu+2) sum for the last.
  if (!accumulate) out.setZero();
  const double c = scale * period;
  Eigen::Vector3d suffix = Eigen::Vector3d::Zero();
  Eigen::Vector3d last = Eigen::Vector3d::Zero();
  for (int t = hp - 1; t >= hu - 1; --t) last += (rest ? 1.0 : t - hu + 2) * v.col(t);
  out.segment<3>(3 * (hu - 1)) += c * last;
  for (int t = hp - 1; t >= 0; --t) {
    suffix += v.col(t);
    if (t < hu - 1) out.segment<3>(3 * t) += c * suffix;
  }
}

void Horizon::transpose_sums(const Eigen::Ref<const Eigen::Matrix3Xd>& v, Eigen::Ref<Eigen::VectorXd> out) const {
  // transpose_apply's loops with the factor 1 and nothing to add to.
  Eigen::Vector3d suffix = Eigen::Vector3d::Zero();
  Eigen::Vector3d last = Eigen::Vector3d::Zero();
  for (int t = hp - 1; t >= hu - 1; --t) last += (rest ? 1.0 : t - hu + 2) * v.col(t);
  out.segment<3>(3 * (hu - 1)) = last;
  for (int t = hp - 1; t >= 0; --t) {
    suffix += v.col(t);
    if (t < hu - 1) out.segment<3>(3 * t) = suffix;
  }
}

void Horizon::add_kron_blocks(const Eigen::Ref<const Eigen::Matrix3Xd>& M, double scale,
                              Eigen::Ref<Eigen::MatrixXd> H, Eigen::Ref<Eigen::Matrix3Xd> suffix) const {
  // sum_t Lhat(t,s1) Lhat(t,s2) M_t: s1, s2 < Hu-1 -> suffix sum from max(s1, s2); with the last
  // column the weights (t-Hu+2) and (t-Hu+2)^2 over t >= Hu-1.
  Eigen::Matrix3d acc = Eigen::Matrix3d::Zero();
  for (int t = hp - 1; t >= 0; --t) {
    acc += M.block<3, 3>(0, 3 * t);
    suffix.block<3, 3>(0, 3 * t) = acc;
  }
  Eigen::Matrix3d s1 = Eigen::Matrix3d::Zero(), s2 = Eigen::Matrix3d::Zero();
  for (int t = hu - 1; t < hp; ++t) {
    const double c = rest ? 1.0 : t - hu + 2;
    s1 += c * M.block<3, 3>(0, 3 * t);
    s2 += c * c * M.block<3, 3>(0, 3 * t);
  }
  const double k = scale * period * period;
  const int l = hu - 1;
  for (int a = 0; a < l; ++a) {
    for (int b = 0; b < l; ++b) H.block<3, 3>(3 * a, 3 * b) += k * suffix.block<3, 3>(0, 3 * std::max(a, b));
    H.block<3, 3>(3 * a, 3 * l) += k * s1;
    H.block<3, 3>(3 * l, 3 * a) += k * s1;
  }
  H.block<3, 3>(3 * l, 3 * l) += k * s2;
}

Eigen::MatrixXd dense_pu(const Horizon& h) {
  // Eq. A.4 literally: block (t, s) = A^(t-s) B for s < Hu-1, sum_{i=0}^{t-Hu+1} A^i B in the last column
  // (a plan that ends at rest: A^(t-s) B in the last column too, its input applied once).
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(3 * h.hp, 3 * h.hu);
  const Eigen::Matrix3d B = h.period * Eigen::Matrix3d::Identity();
  for (int t = 0; t < h.hp; ++t)
    for (int s = 0; s < h.hu; ++s) {
      if (s < h.hu - 1 || h.rest) {
        if (s <= t) P.block<3, 3>(3 * t, 3 * s) = B;  // A^(t-s) = I
      } else if (t >= s) {
        P.block<3, 3>(3 * t, 3 * s) = (t - s + 1) * B;
      }
    }
  return P;
}

Potential limit_potential(Limit kind, double delta, double limit, double gain, double range, double eps) {
  Potential p;
  const double w_raw = kind == Limit::kCollision ? delta - limit : limit - delta;  // gap to the limit
  const double w = std::max(w_raw, eps);
  if (!(w > 0.0) || !(w < range)) return p;  // outside the potential's range (or exact at the singularity)
  double phi, phi_w, phi_ww;
  if (std::isinf(range)) {
    // Eq. 26 / Eq. 30: k / w^2.
    phi = gain / (w * w);
    phi_w = -2.0 * gain / (w * w * w);
    phi_ww = 6.0 * gain / (w * w * w * w);
  } else {
    // Robust: k (1/w - 1/s)^2 on (0, s), C1 to zero at w = s.
    const double a = 1.0 / w - 1.0 / range;
    phi = gain * a * a;
    phi_w = -2.0 * gain * a / (w * w);
    phi_ww = 2.0 * gain / (w * w * w * w) + 4.0 * gain * a / (w * w * w);
  }
  p.value = phi;
  p.d1 = kind == Limit::kCollision ? phi_w : -phi_w;  // dw/ddelta = +1 (collision), -1 (connectivity)
  p.d2 = phi_ww;
  if (w_raw < eps) {
    // Inside the saturation: keep the slope of the gap eps, and a curvature no larger than
    // |slope| / (eps - w), so that the quadratic model alone moves the distance back out to the
    // gap eps (a curvature taken at eps would make the term a stiff spring around the
    // linearisation point, holding a violation instead of correcting it).
    p.d2 = std::min(p.d2, std::abs(p.d1) / (eps - w_raw));
  }
  return p;
}

double linearised_average_distance(const Horizon& h, double squared_norm, const Eigen::Ref<const Eigen::VectorXd>& sums,
                                   Eigen::Ref<Eigen::VectorXd> grad) {
  // Eq. 24: ||P_X x_i - Y_j||^2 / Hp + (2/Hp) (P_X x_i - Y_j)' P_U U.
  grad = ((2.0 / h.hp) * h.period) * sums;
  return squared_norm / h.hp;
}

double linearised_average_distance(const Horizon& h, const Eigen::Ref<const Eigen::Matrix3Xd>& e0,
                                   Eigen::Ref<Eigen::VectorXd> grad) {
  h.transpose_sums(e0, grad);
  return linearised_average_distance(h, e0.squaredNorm(), grad, grad);
}

QuadraticModel averaged_soft_model(const Horizon& h, Limit kind, const Eigen::Ref<const Eigen::Matrix3Xd>& e0,
                                   double limit, double gain, double range, double eps,
                                   Eigen::Ref<Eigen::VectorXd> grad) {
  h.transpose_sums(e0, grad);
  return averaged_soft_model(h, kind, e0.squaredNorm(), grad, limit, gain, range, eps, grad);
}

QuadraticModel averaged_soft_model(const Horizon& h, Limit kind, double squared_norm,
                                   const Eigen::Ref<const Eigen::VectorXd>& sums, double limit, double gain,
                                   double range, double eps, Eigen::Ref<Eigen::VectorXd> grad) {
  QuadraticModel m;
  // Eq. 19 at U = 0.
  m.delta = std::sqrt(squared_norm / h.hp);
  m.potential = limit_potential(kind, m.delta, limit, gain, range, eps);
  if (m.potential.d1 == 0.0 && m.potential.d2 == 0.0) return m;
  m.active = true;
  const double delta = std::max(m.delta, 1e-9);
  // grad(delta) = P_U' e0 / (Hp delta); at delta = 0 any direction increases it: take x.
  if (m.delta > 1e-12) {
    grad = ((1.0 / (h.hp * delta)) * h.period) * sums;  // sums may be grad itself (elementwise)
  } else {
    grad.setZero();
    for (int s = 0; s < h.hu; ++s) grad(3 * s) = h.period * h.lhat.col(s).sum() / h.hp;
  }
  const double d1 = m.potential.d1, d2 = m.potential.d2;
  // Exact Hessian of rho(delta(U)): (rho'' - rho'/delta) grad grad' + (rho'/delta) P_U'MP_U/Hp.
  m.rank1_exact = d2 - d1 / delta;
  m.pp_exact = d1 / delta;
  m.rank1_kept = std::max(0.0, m.rank1_exact);
  m.pp_kept = std::max(0.0, m.pp_exact);
  return m;
}

QuadraticModel add_averaged_soft(const Horizon& h, Limit kind, const Eigen::Ref<const Eigen::Matrix3Xd>& e0,
                                 const Eigen::Vector3d& mask3, double limit, double gain, double range,
                                 double eps, Eigen::Ref<Eigen::MatrixXd> H, Eigen::Ref<Eigen::VectorXd> f,
                                 Eigen::Ref<Eigen::VectorXd> grad) {
  const QuadraticModel m = averaged_soft_model(h, kind, e0, limit, gain, range, eps, grad);
  if (!m.active) return m;
  // Eq. 27 / 31: the linear term rho' grad(delta) (= -k_rho P_U'(P_X x - Y) of the paper).
  f += m.potential.d1 * grad;
  // Eq. 28 / 32 convexified: the positive semidefinite part only.
  if (m.rank1_kept > 0.0) H.noalias() += m.rank1_kept * grad * grad.transpose();
  if (m.pp_kept > 0.0) {
    const double c = m.pp_kept * h.period * h.period / h.hp;
    for (int a = 0; a < h.hu; ++a)
      for (int b = 0; b < h.hu; ++b)
        for (int d = 0; d < 3; ++d) H(3 * a + d, 3 * b + d) += c * h.ltl(a, b) * mask3(d);
  }
  return m;
}

int accumulate_per_step_soft(Limit kind, const Eigen::Vector3d& x0, const Eigen::Ref<const Eigen::Matrix3Xd>& Xlin,
                             const Eigen::Ref<const Eigen::Matrix3Xd>& Y, const Eigen::Vector3d& mask3,
                             double limit, double gain, double range, double eps, double scale,
                             const Eigen::Vector3d& fallback_direction, Eigen::Ref<Eigen::Matrix3Xd> q,
                             Eigen::Ref<Eigen::Matrix3Xd> M, Eigen::Matrix3Xd* dropped) {
  int active = 0;
  const Eigen::Matrix3d P = mask3.asDiagonal();
  for (int t = 0; t < Xlin.cols(); ++t) {
    const Eigen::Vector3d d = mask3.cwiseProduct(Xlin.col(t) - Y.col(t));
    const double delta = d.norm();
    const Potential p = limit_potential(kind, delta, limit, gain, range, eps);
    if (p.d1 == 0.0 && p.d2 == 0.0) continue;
    ++active;
    Eigen::Vector3d n;
    if (delta > 1e-12) {
      n = d / delta;
    } else {
      n = mask3.cwiseProduct(fallback_direction);
      n /= std::max(n.norm(), 1e-300);
    }
    const double de = std::max(delta, 1e-9);
    const Eigen::Matrix3d nn = n * n.transpose();
    // Hessian of rho(||x - y||) in x: rho'' n n' + (rho'/delta)(P - n n'); keep the PSD part.
    const Eigen::Matrix3d Mt = scale * (std::max(0.0, p.d2) * nn + std::max(0.0, p.d1 / de) * (P - nn));
    const Eigen::Vector3d g = scale * p.d1 * n;
    q.col(t) += g - Mt * (Xlin.col(t) - x0);
    M.block<3, 3>(0, 3 * t) += Mt;
    if (dropped)
      dropped->block<3, 3>(0, 3 * t) += scale * (std::min(0.0, p.d2) * nn + std::min(0.0, p.d1 / de) * (P - nn));
  }
  return active;
}

}  // namespace fmpc::terms
