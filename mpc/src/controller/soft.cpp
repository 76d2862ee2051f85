// Soft terms: the per-step fading potentials of the robust formulation (terms.hpp:
// accumulate_per_step_soft, per pair into q and M) and the Hessian parts of all soft terms of a
// step added to H and f at once.
#include "impl.hpp"

#include <fmpc/qp/cholesky.hpp>

namespace fmpc {

using namespace controller;

void Controller::Impl::per_step_soft(terms::Limit kind, const Eigen::Ref<const Eigen::Matrix3Xd>& Y,
                                     const Eigen::Vector3d& mask3, double limit, double gain, double range, double eps,
                                     const Eigen::Vector3d& direction) {
  const double per_step_scale = 1.0 / hp;  // per-step potentials averaged over the horizon
  terms::accumulate_per_step_soft(kind, x0_cache, Xlin, Y, mask3, limit, gain, range, eps, per_step_scale, direction,
                                  q, M);
}

void Controller::Impl::add_soft_hessians(bool any_per_step_soft) {
  if (any_per_step_soft) {
    h_soft = true;
    hz.add_kron_blocks(M, 1.0, H, suffix);
    hz.transpose_apply(q, f, 1.0, true);
  }
  // The averaged soft terms' Hessian parts (Eq. 28 / 32 convexified), all pairs at once: one
  // rank-k update and one pass for the Kronecker part, on the lower triangle, then mirrored where
  // the upper triangle is read (per pair, 7 full rank-one updates and 7 passes cost 0.8 us more
  // at Hp 15).
  if (n_soft > 0 || pp_soft.any()) {
    h_soft = true;
    // Our kernel on contiguous columns (Eigen's per-column block expressions cost 1.4 us more).
    double* h = H.data();
    qp::dense::rank_update_lower(Gsoft.data(), static_cast<int>(Gsoft.rows()), n, n_soft, h, n);
    if (pp_soft.any())
      for (int b = 0; b < hu; ++b)
        for (int a = b; a < hu; ++a) {
          const double l = hz.ltl(a, b);
          for (int d = 0; d < 3; ++d) h[static_cast<std::ptrdiff_t>(n) * (3 * b + d) + 3 * a + d] += pp_soft(d) * l;
        }
    if (!s.fast_path || sink)
      for (int j = 0; j < n; ++j)
        for (int i = j + 1; i < n; ++i) h[static_cast<std::ptrdiff_t>(n) * i + j] = h[static_cast<std::ptrdiff_t>(n) * j + i];
  }
}

}  // namespace fmpc
