// Building blocks of the controller's QP (Sec. 3, Appendix A), exposed so that tests can check
// them one by one against the paper's closed forms and finite differences.
// Owns: prediction structure, potentials, their convexified quadratic models. Uses: Eigen only.
//
// Layout: U (3 Hu) stacks u(k|k), ..., u(k+Hu-1|k), each [x y z]; predicted positions are the
// columns t = 0..Hp-1 of a (3 x Hp) matrix, column t = x(k+t+1|k).
#pragma once

#include <Eigen/Core>

namespace fmpc::terms {

//! Eq. 8 / A.3-A.4 with A = I3, B = T I3: P_X = 1_Hp (x) I3 and P_U = T (Lhat (x) I3), where
//! Lhat (Hp x Hu) is lower triangular of ones and its last column counts the held steps.
//! Only the scalar Lhat is stored (Kronecker structure; issue 4).
struct Horizon {
  int hp = 0;                 //!< Hp
  int hu = 0;                 //!< Hu <= Hp
  double period = 0.0;        //!< T [s]
  Eigen::MatrixXd lhat;       //!< (Hp x Hu) Eq. A.4 divided by T, scalar part
  Eigen::MatrixXd ltl;        //!< (Hu x Hu) Lhat' Lhat (so P_U'P_U = T^2 ltl (x) I3)
  //! false: the last input is held to Hp (Eq. 8); true: the plan ends at rest, u'(k+q) = 0 for
  //! q >= Hu (robust formulation: a plan the next step can always fall back to).
  bool rest = false;

  Horizon() = default;
  Horizon(int prediction_horizon, int control_horizon, double period, bool rest = false);

  //! Eq. A.3: column t of X (3 x Hp) = x0 + T sum_s Lhat(t,s) u_s. No allocation.
  void positions(const Eigen::Vector3d& x0, const Eigen::Ref<const Eigen::VectorXd>& U,
                 Eigen::Ref<Eigen::Matrix3Xd> X) const;
  //! out (3 Hu) = P_U' v = T sum_t Lhat(t,s) v_t, v (3 x Hp). Adds to out when accumulate.
  void transpose_apply(const Eigen::Ref<const Eigen::Matrix3Xd>& v, Eigen::Ref<Eigen::VectorXd> out,
                       double scale, bool accumulate) const;
  //! out (3 Hu) = sum_t Lhat(t,s) v_t, the sums of transpose_apply without any factor:
  //! transpose_apply(v, out, scale, false) equals (scale * T) * these sums bit for bit. Hu <= Hp
  //! (as the settings require).
  void transpose_sums(const Eigen::Ref<const Eigen::Matrix3Xd>& v, Eigen::Ref<Eigen::VectorXd> out) const;
  //! H (3Hu x 3Hu) += scale * sum_t (Lhat(t,:)' Lhat(t,:)) (x) M_t, M (3 x 3Hp) the 3x3 blocks per
  //! step. Uses suffix sums over the steps (O(Hp + Hu^2) blocks), not the dense product.
  void add_kron_blocks(const Eigen::Ref<const Eigen::Matrix3Xd>& M, double scale,
                       Eigen::Ref<Eigen::MatrixXd> H, Eigen::Ref<Eigen::Matrix3Xd> suffix) const;
};

//! Dense P_U (3Hp x 3Hu) of Eq. A.4, built literally from its definition. For tests and the
//! LLT benchmark only (never on the control path).
Eigen::MatrixXd dense_pu(const Horizon& h);

enum class Limit { kCollision, kConnectivity };

//! A potential of the distance delta and its first two derivatives with respect to delta.
struct Potential {
  double value = 0.0;
  double d1 = 0.0;  //!< d rho / d delta
  double d2 = 0.0;  //!< d^2 rho / d delta^2
};

//! Eq. 26 (collision, limit D) and Eq. 30 (connectivity, limit E) when range is infinite:
//! k / (delta - limit)^2. With a finite range (robust formulation) the fading potential
//! k (1/w - 1/range)^2 for gap w in (0, range), 0 beyond (C1 at w = range), where the gap is
//! w = delta - D (collision) or w = E - delta (connectivity).
//! Saturation: for w < eps the slope is the one at the gap eps, so inside the limit the gradient
//! keeps pointing out of the violation, and the curvature is min(rho''(eps), |rho'(eps)|/(eps - w)),
//! so that a Newton step on the term alone reaches the gap eps (eps = 0: the exact potential).
Potential limit_potential(Limit kind, double delta, double limit, double gain, double range, double eps);

//! What the quadratic model of one averaged soft term kept and dropped (for tests).
struct QuadraticModel {
  double delta = 0.0;           //!< delta_ij(0) (Eq. 19)
  Potential potential;          //!< at delta (saturated)
  double rank1_exact = 0.0;     //!< rho'' - rho'/delta: coefficient of grad(delta) grad(delta)'
  double rank1_kept = 0.0;      //!< max(0, rank1_exact)
  double pp_exact = 0.0;        //!< rho'/delta: coefficient of P_U'P_U / Hp (masked)
  double pp_kept = 0.0;         //!< max(0, pp_exact)
  bool active = false;          //!< the potential is non-zero here
};

//! Eq. 26-28 / 30-32, convexified: the soft term rho(delta(U)) on the horizon-averaged distance
//! (Eq. 19) quadratised at U = 0 and added to (H, f) of 1/2 U'HU + f'U. e0 (3 x Hp) =
//! P_X x_i(k) - Y_j(k+1), already masked (x-y mode: z row zero). mask3 is the same mask as a
//! diagonal (1 1 0 or 1 1 1). Exact Hessian = rank1_exact grad grad' + pp_exact P_U'P_U/Hp;
//! only the positive semidefinite part (the kept coefficients) is added. grad (3Hu) scratch.
QuadraticModel add_averaged_soft(const Horizon& h, Limit kind, const Eigen::Ref<const Eigen::Matrix3Xd>& e0,
                                 const Eigen::Vector3d& mask3, double limit, double gain, double range,
                                 double eps, Eigen::Ref<Eigen::MatrixXd> H, Eigen::Ref<Eigen::VectorXd> f,
                                 Eigen::Ref<Eigen::VectorXd> grad);
//! The same model without adding it: the coefficients, and grad = grad(delta) at U = 0 (3Hu) when active (else unspecified).
//! add_averaged_soft adds potential.d1 grad to f, rank1_kept grad grad' and
//! pp_kept T^2 (Lhat'Lhat (x) diag(mask3)) / Hp to H; the controller accumulates those terms of
//! several pairs and adds them at once (one rank-k update, one pass for the Kronecker part).
QuadraticModel averaged_soft_model(const Horizon& h, Limit kind, const Eigen::Ref<const Eigen::Matrix3Xd>& e0,
                                   double limit, double gain, double range, double eps,
                                   Eigen::Ref<Eigen::VectorXd> grad);

//! Per-step soft term (robust formulation): scale * sum_t rho(||mask (x_i(t) - y(t))||), its
//! quadratic model around the linearisation positions Xlin (3 x Hp) in position space:
//! per step gradient g_t and PSD Hessian M_t = max(0,rho'') n n' + max(0, rho'/delta)(mask - n n').
//! Accumulates q_t = g_t - M_t (Xlin_t - x0) into q (3 x Hp) and M_t into M (3 x 3Hp); the caller
//! expands them once into (H, f) with Horizon::add_kron_blocks / transpose_apply.
//! Returns the number of steps where the potential is active.
int accumulate_per_step_soft(Limit kind, const Eigen::Vector3d& x0, const Eigen::Ref<const Eigen::Matrix3Xd>& Xlin,
                             const Eigen::Ref<const Eigen::Matrix3Xd>& Y, const Eigen::Vector3d& mask3,
                             double limit, double gain, double range, double eps, double scale,
                             const Eigen::Vector3d& fallback_direction, Eigen::Ref<Eigen::Matrix3Xd> q,
                             Eigen::Ref<Eigen::Matrix3Xd> M, Eigen::Matrix3Xd* dropped = nullptr);

//! Eq. 24: linearised squared average distance at U = 0: value (||e0||^2 / Hp) and gradient
//! (2/Hp) P_U' e0 written into grad (3Hu).
double linearised_average_distance(const Horizon& h, const Eigen::Ref<const Eigen::Matrix3Xd>& e0,
                                   Eigen::Ref<Eigen::VectorXd> grad);

//! The same two, bit for bit, from what they share: squared_norm = ||e0||^2 and
//! sums = Horizon::transpose_sums(e0) (the controller computes them once per pair). sums may be
//! grad itself. averaged_soft_model writes grad only when the model is active.
QuadraticModel averaged_soft_model(const Horizon& h, Limit kind, double squared_norm,
                                   const Eigen::Ref<const Eigen::VectorXd>& sums, double limit, double gain,
                                   double range, double eps, Eigen::Ref<Eigen::VectorXd> grad);
double linearised_average_distance(const Horizon& h, double squared_norm, const Eigen::Ref<const Eigen::VectorXd>& sums,
                                   Eigen::Ref<Eigen::VectorXd> grad);

}  // namespace fmpc::terms
