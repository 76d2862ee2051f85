// A minimal lockstep closed loop for the controller tests (the real simulator lives in sim/):
// two-phase steps as in the simulator: at step k every agent gets, from each graph neighbour, the
// message {stamp t_k, position x_j(k) + noise, plan_stamp t_{k-1}, plan U_j*(k-1)} (no plan in the
// decentralized architecture) and senses every other quadcopter (noisy); all compute; then all
// move x(k+1) = x(k) + T u(k). Buffers are sized once, so steady-state steps do not allocate.
#pragma once

#include <fmpc/mpc/controller.hpp>

#include <Eigen/Core>
#include <functional>
#include <random>
#include <vector>

namespace fmpc::testing {

struct Scenario {
  ControllerSettings settings;
  std::vector<Eigen::Vector3d> starts;
  std::vector<Eigen::Vector3d> goals;       //!< displacements d_i = goal_i - mean(goals)
  Eigen::MatrixXi adjacency;                //!< (i, j) != 0: i receives from j; empty = complete
  std::vector<Obstacle> obstacles;
  double noise = 0.0;                       //!< [m] std of communicated / sensed positions
  int steps = 300;
  bool second_pass = false;                 //!< re-solve once first-pass plans are exchanged
  unsigned seed = 1;
};

struct Outcome {
  double min_distance = 1e9;      //!< [m] closest pair over every step
  double final_formation_error = 0.0;  //!< [m] max_ij |(x_i - x_j) - (d_i - d_j)|
  double final_goal_error = 0.0;  //!< [m] max_i |x_i - goal_i|
  int relaxed = 0, fallback = 0;
  bool finite = true;
  bool reached(double tol = 0.05) const { return finite && final_formation_error < tol; }
};

class Loop {
 public:
  explicit Loop(const Scenario& sc) : sc_(sc), rng_(sc.seed), noise_(0.0, 1.0) {
    const int n = static_cast<int>(sc.starts.size());
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (const auto& g : sc.goals) centre += g / n;
    adj_ = sc.adjacency.size() ? sc.adjacency : Eigen::MatrixXi(Eigen::MatrixXi::Ones(n, n) - Eigen::MatrixXi::Identity(n, n));
    for (int i = 0; i < n; ++i) d_.push_back(sc.goals[i] - centre);
    for (int i = 0; i < n; ++i) {
      FormationData f;
      f.id = i;
      f.displacement = d_[i];
      for (int j = 0; j < n; ++j)
        if (adj_(i, j) && j != i) f.neighbours.push_back({j, d_[j]});
      ctl_.emplace_back(sc.settings, f);
    }
    x_ = sc.starts;
    u_.assign(n, Eigen::Vector3d::Zero());
    last_.assign(n, AgentMessage{});
    for (int i = 0; i < n; ++i) {
      last_[i].id = i;
      last_[i].plan_length = 0;
    }
    msgs_.resize(n);
    sensed_.resize(n);
    for (int i = 0; i < n; ++i) {
      msgs_[i].reserve(n);
      sensed_[i].reserve(n);
    }
    fresh_.assign(n, AgentMessage{});
  }

  Controller& controller(int i) { return ctl_[i]; }
  //! Called after every controller step with its input and output (tests step a second
  //! controller on the very same input: same QPs, no closed-loop amplification).
  std::function<void(int agent, const StepInput& in, const StepOutput& out)> observer;
  const std::vector<Eigen::Vector3d>& positions() const { return x_; }

  //! One lockstep step k (time k T). Returns false if any command was not finite.
  bool step(int k, Outcome& out) {
    const int n = static_cast<int>(x_.size());
    const double T = sc_.settings.period;
    const double t = k * T;
    const bool distributed = sc_.settings.architecture == Architecture::kDistributed;
    for (int i = 0; i < n; ++i) {
      msgs_[i].clear();
      sensed_[i].clear();
      for (int j = 0; j < n; ++j) {
        if (j == i) continue;
        const Eigen::Vector3d noisy = x_[j] + sc_.noise * Eigen::Vector3d(noise_(rng_), noise_(rng_), noise_(rng_));
        if (adj_(i, j)) {
          AgentMessage m = last_[j];
          m.id = j;
          m.stamp = t;
          m.position = noisy;
          if (!distributed) m.plan_length = 0;
          msgs_[i].push_back(m);
        }
        sensed_[i].push_back(SensedAgent{j, noisy});
      }
    }
    bool ok = true;
    for (int pass = 0; pass < (sc_.second_pass ? 2 : 1); ++pass) {
      for (int i = 0; i < n; ++i) {
        StepInput in;
        in.time = t;
        in.position = x_[i];
        in.messages = msgs_[i];
        in.sensed = sensed_[i];
        in.obstacles = sc_.obstacles;
        const StepOutput& o = ctl_[i].step(in);
        if (observer) observer(i, in, o);
        u_[i] = o.command;
        ok &= o.command.allFinite();
        if (pass == 0 || !sc_.second_pass) {
          out.relaxed += o.status == StepStatus::kRelaxed;
          out.fallback += o.status == StepStatus::kFallback;
        }
        fresh_[i] = ctl_[i].message(in);
      }
      if (sc_.second_pass && pass == 0) {
        // Exchange the first-pass plans (plan_stamp = t) and solve again.
        for (int i = 0; i < n; ++i)
          for (auto& m : msgs_[i]) {
            const Eigen::Vector3d p = m.position;
            m = fresh_[m.id];
            m.position = p;
            if (!distributed) m.plan_length = 0;
          }
      }
    }
    for (int i = 0; i < n; ++i) {
      last_[i] = fresh_[i];
      x_[i] += T * u_[i];
    }
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) out.min_distance = std::min(out.min_distance, (x_[i] - x_[j]).norm());
    return ok;
  }

  Outcome run() {
    Outcome out;
    const int n = static_cast<int>(x_.size());
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) out.min_distance = std::min(out.min_distance, (x_[i] - x_[j]).norm());
    for (int k = 0; k < sc_.steps; ++k) out.finite &= step(k, out);
    finish(out);
    return out;
  }

  void finish(Outcome& out) const {
    const int n = static_cast<int>(x_.size());
    out.final_formation_error = 0.0;
    out.final_goal_error = 0.0;
    for (int i = 0; i < n; ++i) {
      out.finite &= x_[i].allFinite();
      out.final_goal_error = std::max(out.final_goal_error, (x_[i] - sc_.goals[i]).norm());
      for (int j = 0; j < n; ++j)
        out.final_formation_error = std::max(out.final_formation_error, ((x_[i] - x_[j]) - (d_[i] - d_[j])).norm());
    }
  }

 private:
  Scenario sc_;
  std::mt19937 rng_;
  std::normal_distribution<double> noise_;
  Eigen::MatrixXi adj_;
  std::vector<Eigen::Vector3d> d_, x_, u_;
  std::vector<Controller> ctl_;
  std::vector<AgentMessage> last_, fresh_;
  std::vector<std::vector<AgentMessage>> msgs_;
  std::vector<std::vector<SensedAgent>> sensed_;
};

//! Two quadcopters on opposite corners of a 2 m square swapping (issue 2 section 4; Fig. 3-5).
inline Scenario corner_swap(const ControllerSettings& s, double noise, unsigned seed) {
  Scenario sc;
  sc.settings = s;
  sc.starts = {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(2, 2, 1)};
  sc.goals = {Eigen::Vector3d(2, 2, 1), Eigen::Vector3d(0, 0, 1)};
  sc.noise = noise;
  sc.seed = seed;
  return sc;
}

//! Four quadcopters on the corners of a 2 m square, each going to the opposite corner.
inline Scenario diagonal_cross(const ControllerSettings& s, double noise, unsigned seed) {
  Scenario sc;
  sc.settings = s;
  sc.starts = {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(2, 0, 1), Eigen::Vector3d(2, 2, 1), Eigen::Vector3d(0, 2, 1)};
  sc.goals = {sc.starts[2], sc.starts[3], sc.starts[0], sc.starts[1]};
  sc.noise = noise;
  sc.seed = seed;
  return sc;
}

}  // namespace fmpc::testing
