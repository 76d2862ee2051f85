// Issue 13: the robust formulation's safety guarantee, checked on random dense configurations.
//
// The claim (docs/controller.md, "Safety at any density"): when every quadcopter runs this
// controller and starts at least D + margin from every other one (in the collision plane), the
// command each returns keeps every pair at least D apart during the whole next period, whatever
// the QP does (optimal, relaxed or fallback), whatever the plans it was told (stale, adversarial,
// missing), provided the positions it senses are within a small error (here 0.01 m, in a ball)
// of the truth. Kinematic motion is a straight segment per period, so the distance of a pair over
// the period is checked exactly (segment_min), which also bounds 10 interpolated points.
//
// The second claim: the relaxed QP never trades separation for slack while a command that keeps
// separation exists. Its oracle: the cell polytope of the first input (one half-space per nearby
// quadcopter, the velocity box) is non-empty, checked by enumerating the vertices of the polytope
// (all triples of its planes, or pairs of lines in the x-y plane), independently of the solver.
#include <fmpc/mpc/controller.hpp>

#include <Eigen/LU>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

namespace fmpc {
namespace {

std::uint64_t test_seed(std::uint64_t fallback) {
  const char* s = std::getenv("FMPC_TEST_SEED");
  const std::uint64_t seed = s ? std::strtoull(s, nullptr, 10) : fallback;
  std::printf("seed %llu (FMPC_TEST_SEED to replay)\n", static_cast<unsigned long long>(seed));
  return seed;
}

int trials(int fallback) {
  const char* s = std::getenv("FMPC_SAFETY_TRIALS");
  return s ? std::max(1, std::atoi(s)) : fallback;
}

//! min over s in [0, 1] of |a0 + s (a1 - a0)|.
double segment_min(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1) {
  const Eigen::Vector3d v = a1 - a0;
  const double vv = v.squaredNorm();
  const double s = vv > 0.0 ? std::clamp(-a0.dot(v) / vv, 0.0, 1.0) : 0.0;
  return (a0 + s * v).norm();
}

struct Dense {
  std::vector<Eigen::Vector3d> x;     //!< positions
  std::vector<Eigen::Vector3d> goal;  //!< where each is pulled to
  Plane plane = Plane::kXY;
};

Eigen::Vector3d mask(Plane p) { return p == Plane::kXY ? Eigen::Vector3d(1, 1, 0) : Eigen::Vector3d::Ones(); }

//! n quadcopters in a box at density near the packing limit, every pair at least `min_gap` apart.
Dense dense_configuration(std::mt19937_64& rng, int n, Plane plane, double min_gap) {
  Dense d;
  d.plane = plane;
  const bool planar = plane == Plane::kXY;
  const double side = planar ? 0.8 * std::sqrt(static_cast<double>(n)) : 0.85 * std::cbrt(static_cast<double>(n));
  std::uniform_real_distribution<double> u(0.0, side);
  const Eigen::Vector3d m = mask(plane);
  while (static_cast<int>(d.x.size()) < n) {
    const Eigen::Vector3d p(u(rng), u(rng), planar ? 1.0 : 1.0 + u(rng));
    bool ok = true;
    for (const auto& q : d.x) ok &= m.cwiseProduct(p - q).norm() >= min_gap;
    if (ok) d.x.push_back(p);
  }
  // Goals: the configuration reflected through its centre (everyone crosses everyone).
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : d.x) c += p / n;
  for (const auto& p : d.x) d.goal.push_back(2.0 * c - p);
  return d;
}

Eigen::Vector3d in_ball(std::mt19937_64& rng, double r, bool planar) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (;;) {
    const Eigen::Vector3d v(u(rng), u(rng), planar ? 0.0 : u(rng));
    if (v.squaredNorm() <= 1.0) return r * v;
  }
}

ControllerSettings dense_settings(Plane plane, Architecture a) {
  ControllerSettings s;  // robust defaults
  s.architecture = a;
  s.collision.plane = plane;
  s.connectivity.constraints = ConstraintMode::kNone;
  s.velocity_min = Eigen::Vector3d::Constant(-2.0);
  s.velocity_max = Eigen::Vector3d::Constant(2.0);
  s.max_neighbours = 64;
  return s;
}

//! A swarm of controllers over a dense configuration, stepped in lockstep with messages whose
//! plans are either the true last plans or random ones (adversarial), stale or missing.
class DenseSwarm {
 public:
  DenseSwarm(const Dense& d, Architecture a, std::mt19937_64& rng) : d_(d), rng_(rng) {
    const int n = static_cast<int>(d.x.size());
    const ControllerSettings s = dense_settings(d.plane, a);
    for (int i = 0; i < n; ++i) {
      FormationData f;
      f.id = i;
      f.displacement = d.goal[i];
      for (int j = 0; j < n; ++j)
        if (j != i) f.neighbours.push_back({j, d.goal[j]});
      ctl_.emplace_back(s, f);
    }
    last_.resize(n);
    for (int i = 0; i < n; ++i) last_[i].id = i;
    x_ = d.x;
  }

  //! One lockstep step at time k T. plans: 0 true, 1 random, 2 random and stale (two periods),
  //! 3 none (messages lost, sensing only). Returns the closest approach of any pair during the
  //! period, exact; statuses are counted.
  double step(int k, int plans, double noise, int* relaxed, int* fallback) {
    const int n = static_cast<int>(x_.size());
    const double T = ctl_[0].settings().period;
    const double t = k * T;
    const bool planar = d_.plane == Plane::kXY;
    std::uniform_real_distribution<double> vel(-2.0, 2.0);
    std::vector<Eigen::Vector3d> u(n);
    std::vector<AgentMessage> fresh(n);
    for (int i = 0; i < n; ++i) {
      std::vector<AgentMessage> msgs;
      std::vector<SensedAgent> sensed;
      for (int j = 0; j < n; ++j) {
        if (j == i) continue;
        const Eigen::Vector3d seen = x_[j] + in_ball(rng_, noise, planar);
        sensed.push_back({j, seen});
        if (plans == 3) continue;
        AgentMessage m = last_[j];
        m.id = j;
        m.stamp = plans == 2 ? t - 2 * T : t;
        m.position = plans == 2 ? Eigen::Vector3d(seen - 2 * T * Eigen::Vector3d(vel(rng_), vel(rng_), 0.0)) : seen;
        if (plans >= 1) {
          m.plan_stamp = plans == 2 ? t - 3 * T : t - T;
          m.plan_length = ctl_[0].settings().control_horizon;
          for (int s = 0; s < m.plan_length; ++s) m.plan[s] = Eigen::Vector3d(vel(rng_), vel(rng_), planar ? 0.0 : vel(rng_));
        }
        msgs.push_back(m);
      }
      StepInput in;
      in.time = t;
      in.position = x_[i];
      in.messages = msgs;
      in.sensed = sensed;
      const StepOutput& o = ctl_[i].step(in);
      u[i] = o.command;
      *relaxed += o.status == StepStatus::kRelaxed;
      *fallback += o.status == StepStatus::kFallback;
      fresh[i] = ctl_[i].message(in);
    }
    const Eigen::Vector3d m = mask(d_.plane);
    double closest = 1e9;
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) {
        const Eigen::Vector3d a0 = m.cwiseProduct(x_[i] - x_[j]);
        const Eigen::Vector3d a1 = m.cwiseProduct(x_[i] + T * u[i] - x_[j] - T * u[j]);
        closest = std::min(closest, segment_min(a0, a1));
        // The same at 10 interpolated points per period (what the issue names).
        for (int p = 1; p <= 10; ++p) EXPECT_GE(((1.0 - p / 10.0) * a0 + p / 10.0 * a1).norm(), closest - 1e-12);
      }
    for (int i = 0; i < n; ++i) {
      x_[i] += T * u[i];
      last_[i] = fresh[i];
    }
    return closest;
  }

 private:
  Dense d_;
  std::mt19937_64& rng_;
  std::vector<Controller> ctl_;
  std::vector<AgentMessage> last_;
  std::vector<Eigen::Vector3d> x_;
};

// A quadcopter known only by an old message (not sensed: the sensing radius is shorter than the
// reach) gets a conservative row, its reachable set since that message; such a row can ask the
// impossible (here: be 3 m away from where it was a second ago). The fallback must then still
// keep the cell of the quadcopter sensed right now. A single shared slack (the first version)
// let the impossible row drag the command through that cell: u_x = 2 m/s towards it.
TEST(SafetyCells, OldMessagesNeverWeakenTheCellsOfSensedQuadcopters) {
  for (Architecture a : {Architecture::kDistributed, Architecture::kDecentralized}) {
    ControllerSettings s = dense_settings(Plane::kXY, a);
    s.collision.sensing_radius = 1.0;  // shorter than the reach (about 1.2 m): old rows apply
    ASSERT_LT(s.collision.sensing_radius, safety_reach(s));
    FormationData f;
    f.id = 0;
    f.displacement = Eigen::Vector3d(-5.0, 0.0, 0.0);  // consensus pulls quadcopter 0 towards +x
    f.neighbours = {{1, Eigen::Vector3d::Zero()}, {2, Eigen::Vector3d::Zero()}};
    Controller c(s, f);
    const double t = 10.0, T = s.period;
    const Eigen::Vector3d x0(0.0, 0.0, 1.0), near(0.7, 0.0, 1.0), old(-1.1, 0.0, 1.0);
    std::vector<AgentMessage> msgs(2);
    msgs[0].id = 1;
    msgs[0].stamp = t;
    msgs[0].position = near;
    msgs[1].id = 2;
    msgs[1].stamp = t - 1.0;  // one second old
    msgs[1].position = old;
    const std::vector<SensedAgent> sensed = {{1, near}};
    StepInput in;
    in.time = t;
    in.position = x0;
    in.messages = msgs;
    in.sensed = sensed;
    const StepOutput& o = c.step(in);
    ASSERT_TRUE(o.command.allFinite());
    // The cell of quadcopter 1: the bisector at x = 0.35, (D + margin)/2 = 0.275 to keep.
    const double h = 0.5 * (s.collision.safety_distance + s.collision.margin);
    const double keep = 0.5 * (x0.x() + near.x()) - h - (x0.x() + T * o.command.x());
    std::printf("%s: status %d, u = (%.3f, %.3f), cell slack %.4f m\n", to_string(a), static_cast<int>(o.status),
                o.command.x(), o.command.y(), keep);
    EXPECT_GE(keep, -1e-7);
  }
}

TEST(SafetyCells, RandomDenseConfigurationsKeepEveryPairApartOverEveryPeriod) {
  std::mt19937_64 rng(test_seed(13));
  const double D = 0.5, margin = 0.05, noise = 0.01;
  const int count = trials(12);
  int relaxed = 0, fallback = 0, steps = 0;
  double worst = 1e9;
  for (int trial = 0; trial < count; ++trial) {
    const Plane plane = trial % 2 ? Plane::kXYZ : Plane::kXY;
    const Architecture arch = trial % 4 < 2 ? Architecture::kDistributed : Architecture::kDecentralized;
    std::uniform_int_distribution<int> size(16, 36);
    const int n = size(rng);
    const Dense d = dense_configuration(rng, n, plane, D + margin + 2 * noise);
    DenseSwarm swarm(d, arch, rng);
    for (int k = 0; k < 12; ++k) {
      const int plans = (trial + k) % 4;  // true, random, random and stale, none
      const double closest = swarm.step(k, plans, noise, &relaxed, &fallback);
      ++steps;
      worst = std::min(worst, closest);
      ASSERT_GE(closest, D) << "trial " << trial << " step " << k << " plans " << plans << " n " << n;
    }
  }
  std::printf("%d trials, %d swarm steps: closest approach %.4f m (D %.2f); quadcopter-steps relaxed %d, fallback %d\n",
              count, steps, worst, D, relaxed, fallback);
}

}  // namespace
}  // namespace fmpc

namespace fmpc {
namespace {

//! Is {u in [lo, hi]^3 : A u <= b} non-empty (to tol)? Vertex enumeration: a non-empty bounded
//! polytope has a vertex, the intersection of three of its planes (box faces included) that
//! satisfies every row. planar: u_z = 0 and two planes per vertex.
bool cell_nonempty(const std::vector<Eigen::Vector3d>& A, const std::vector<double>& b, double lo, double hi, bool planar,
                   double tol) {
  std::vector<Eigen::Vector3d> P = A;
  std::vector<double> q = b;
  for (int a = 0; a < (planar ? 2 : 3); ++a) {
    P.push_back(Eigen::Vector3d::Unit(a));
    q.push_back(hi);
    P.push_back(-Eigen::Vector3d::Unit(a));
    q.push_back(-lo);
  }
  const int m = static_cast<int>(P.size());
  auto inside = [&](const Eigen::Vector3d& u) {
    for (int r = 0; r < m; ++r)
      if (P[r].dot(u) > q[r] + tol) return false;
    return true;
  };
  for (int i = 0; i < m; ++i)
    for (int j = i + 1; j < m; ++j) {
      if (planar) {
        Eigen::Matrix2d M;
        M << P[i].x(), P[i].y(), P[j].x(), P[j].y();
        if (std::abs(M.determinant()) < 1e-12) continue;
        const Eigen::Vector2d v = M.inverse() * Eigen::Vector2d(q[i], q[j]);
        if (inside(Eigen::Vector3d(v.x(), v.y(), 0.0))) return true;
        continue;
      }
      for (int k = j + 1; k < m; ++k) {
        Eigen::Matrix3d M;
        M.row(0) = P[i];
        M.row(1) = P[j];
        M.row(2) = P[k];
        if (std::abs(M.determinant()) < 1e-12) continue;
        if (inside(M.inverse() * Eigen::Vector3d(q[i], q[j], q[k]))) return true;
      }
    }
  return false;
}

TEST(SafetyCells, RelaxedStepsNeverGiveUpSeparationWhileACellKeepingCommandExists) {
  std::mt19937_64 rng(test_seed(21));
  const double D = 0.5, margin = 0.05, h = 0.5 * (D + margin), vmax = 2.0;
  const int count = trials(300);
  int conflicted = 0, with_cell = 0, checked = 0;
  for (int trial = 0; trial < count; ++trial) {
    const Plane plane = trial % 2 ? Plane::kXYZ : Plane::kXY;
    const bool planar = plane == Plane::kXY;
    const Architecture arch = trial % 3 ? Architecture::kDistributed : Architecture::kDecentralized;
    ControllerSettings s = dense_settings(plane, arch);
    const double T = s.period;
    std::uniform_int_distribution<int> size(4, 16);
    std::uniform_real_distribution<double> dist(D + margin + 1e-3, 1.4), vel(-vmax, vmax);
    int others = size(rng);
    const Eigen::Vector3d x0(0.0, 0.0, 2.0);
    const Eigen::Vector3d m3 = mask(plane);
    std::vector<Eigen::Vector3d> pos;
    for (int attempt = 0; static_cast<int>(pos.size()) < others && attempt < 5000; ++attempt) {
      const Eigen::Vector3d dir = in_ball(rng, 1.0, planar);
      if (dir.norm() < 0.3) continue;
      const Eigen::Vector3d p = x0 + dist(rng) * dir.normalized();
      bool ok = true;
      for (const auto& q : pos) ok &= m3.cwiseProduct(p - q).norm() >= D + margin;
      if (ok) pos.push_back(p);
    }
    others = static_cast<int>(pos.size());  // as many as fit
    FormationData f;
    f.id = 0;
    f.displacement = Eigen::Vector3d(vel(rng), vel(rng), 0.0);  // a goal through the crowd
    for (int j = 1; j <= others; ++j) f.neighbours.push_back({j, -f.displacement});
    Controller c(s, f);
    // Two steps: the first gives the controller a committed plan, the second is checked. The
    // neighbours' plans are random and head everywhere: the plan-based rows often conflict.
    for (int k = 0; k < 2; ++k) {
      std::vector<AgentMessage> msgs;
      std::vector<SensedAgent> sensed;
      for (int j = 1; j <= others; ++j) {
        sensed.push_back({j, pos[j - 1]});
        AgentMessage msg;
        msg.id = j;
        msg.stamp = k * T;
        msg.position = pos[j - 1];
        msg.plan_stamp = (k - 1) * T;
        msg.plan_length = k > 0 ? s.control_horizon : 0;
        for (int q = 0; q < msg.plan_length; ++q) {
          // Towards quadcopter 0, at full speed: the worst for the plan-based rows.
          const Eigen::Vector3d v = m3.cwiseProduct(x0 - pos[j - 1]).normalized() * vmax;
          msg.plan[q] = v + 0.3 * Eigen::Vector3d(vel(rng), vel(rng), planar ? 0.0 : vel(rng));
        }
        msgs.push_back(msg);
      }
      StepInput in;
      in.time = k * T;
      in.position = x0;
      in.messages = msgs;
      in.sensed = sensed;
      const StepOutput& o = c.step(in);
      if (k == 0) continue;
      // The cells of the first input: n'(x0 + T u - mid) >= h for every other (x-y components in
      // the x-y mode), n from the other to quadcopter 0.
      std::vector<Eigen::Vector3d> A;
      std::vector<double> b;
      for (const auto& p : pos) {
        const Eigen::Vector3d n = m3.cwiseProduct(x0 - p).normalized();
        const Eigen::Vector3d mid = 0.5 * (x0 + p);
        A.push_back(-T * n);  // -n'T u <= n'(x0 - mid) - h
        b.push_back(n.dot(x0 - mid) - h);
      }
      const bool exists = cell_nonempty(A, b, -vmax, vmax, planar, 1e-9);
      conflicted += o.status != StepStatus::kOptimal;
      if (!exists) continue;
      ++with_cell;
      if (o.status == StepStatus::kOptimal) continue;
      ++checked;
      for (size_t r = 0; r < A.size(); ++r)
        EXPECT_LE(A[r].dot(o.command), b[r] + 1e-6)
            << "trial " << trial << " status " << to_string(o.status) << ": the command leaves the cell of quadcopter " << r + 1;
    }
  }
  std::printf("%d trials: %d steps with conflicting rows, %d with a non-empty cell, %d of those relaxed or fallback checked\n",
              count, conflicted, with_cell, checked);
  EXPECT_GE(checked, count / 10) << "too few conflicted steps: the test would not test anything";
}

}  // namespace
}  // namespace fmpc
