// The MPC of one quadcopter (Sec. 3, Appendix A). Built once from settings and formation data
// (setup allocates); step() does not allocate, never throws and never returns NaN.
#pragma once

#include <fmpc/mpc/message.hpp>
#include <fmpc/mpc/obstacle.hpp>
#include <fmpc/mpc/settings.hpp>

#include <Eigen/Core>
#include <memory>
#include <span>
#include <vector>

namespace fmpc {

//! What one quadcopter knows of the formation at setup. The displacements (and the predefined
//! reference) may change at run time (Controller::set_displacements, set_predefined_reference:
//! a formation change, issue 14); the ids do not.
struct FormationData {
  struct Neighbour {
    std::int32_t id = -1;
    Eigen::Vector3d displacement = Eigen::Vector3d::Zero();  //!< d_j [m]
  };
  std::int32_t id = -1;
  Eigen::Vector3d displacement = Eigen::Vector3d::Zero();    //!< d_i [m] (Eq. 2)
  std::vector<Neighbour> neighbours;                         //!< N_i: whom i receives from
  //! Eq. 33 only: r_i at the control steps 0, 1, 2, ... (held after the end). Empty otherwise.
  std::vector<Eigen::Vector3d> predefined_reference;
};

enum class StepStatus {
  kOptimal,     //!< QP solved with every hard constraint
  kRelaxed,     //!< hard constraints conflicted; solved with penalised slacks
  kFallback,    //!< QP failed; a safe finite command (braking / last plan) returned
};
const char* to_string(StepStatus);

//! A virtual leader the quadcopter is informed of (issue 14, docs/controller.md "A virtual
//! leader"): where the formation's reference point should be, now and along the horizon. It
//! enters the dynamic reference (Eq. 11 extended); the predefined one (Eq. 33) has it already.
struct LeaderInput {
  //! (Hp + 1) L(t_k + s T) for s = 0..Hp [m]: the leader now and where it will be. Empty (or
  //! gain 0): no leader, the reference is Eq. 11 as it stands.
  std::span<const Eigen::Vector3d> path;
  double gain = 0.0;  //!< g_i > 0: the leader term's weight in i's consensus
};

struct StepInput {
  double time = 0.0;                                   //!< [s] now, t_k
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  //!< [m] own x_i(k)
  std::span<const AgentMessage> messages;              //!< latest from neighbours (others ignored)
  std::span<const SensedAgent> sensed;                 //!< others' current positions (avoidance)
  std::span<const Obstacle> obstacles;
  LeaderInput leader;                                  //!< none by default
};

//! Issue 13, the robust formulation's safety cells: the distance [m] (collision plane) within
//! which every other quadcopter's current position must be known (sensed) for the guarantee of
//! docs/controller.md: D + margin + 2 T vmax + 0.1, vmax the fastest speed the velocity box
//! allows in the collision plane.
double safety_reach(const ControllerSettings& settings);
//! How many sensed quadcopters a caller should be able to pass (StepInput::sensed): max_sensed
//! nearest first for the horizon, and every one within safety_reach, of which there can be at
//! most ((r + D/2) / (D/2))^dim - 1 at pairwise distance D (dim 2 in the x-y mode, else 3).
int safety_sensing_capacity(const ControllerSettings& settings);

//! Views into the controller's buffers, valid until the next step().
struct StepOutput {
  Eigen::Vector3d command = Eigen::Vector3d::Zero();   //!< u_i(k) [m/s], within velocity bounds
  std::span<const Eigen::Vector3d> plan;               //!< U_i* (Hu) [m/s]
  std::span<const Eigen::Vector3d> predicted;          //!< x_i(k+1..k+Hp | k) [m]
  StepStatus status = StepStatus::kOptimal;
  int iterations = 0;                                  //!< QP active-set changes
  int constraints = 0;                                 //!< rows handed to the solver
  double solve_us = 0.0;                               //!< build + solve wall time [us]
};

//! One QP as the controller handed it to the solver (or would have, on the fast path):
//! minimise 1/2 x'Hx + f'x s.t. lb <= x <= ub, A x <= b; x the solution used. Valid during the
//! call only. In a relaxed step the last variables are the slacks (issue 4: --dump-qp).
struct QpView {
  std::int32_t agent;
  std::int64_t step;                       //!< round(time / T)
  Eigen::Ref<const Eigen::MatrixXd> H;     //!< (n x n)
  Eigen::Ref<const Eigen::VectorXd> f;     //!< (n)
  Eigen::Ref<const Eigen::VectorXd> lb;    //!< (n)
  Eigen::Ref<const Eigen::VectorXd> ub;    //!< (n)
  Eigen::Ref<const Eigen::MatrixXd> A;     //!< (m x n)
  Eigen::Ref<const Eigen::VectorXd> b;     //!< (m)
  Eigen::Ref<const Eigen::VectorXd> x;     //!< (n)
  const char* status;                      //!< StepStatus as text
};

//! Receives every QP a controller forms (set with Controller::set_qp_sink; not owned).
class QpSink {
 public:
  virtual ~QpSink() = default;
  virtual void on_qp(const QpView& qp) = 0;
};

class Controller {
 public:
  //! Throws std::invalid_argument on invalid settings or formation data.
  Controller(const ControllerSettings& settings, const FormationData& formation);
  ~Controller();
  Controller(Controller&&) noexcept;
  Controller& operator=(Controller&&) noexcept;

  const StepOutput& step(const StepInput& input);

  //! The message to broadcast after a step: {id, time, position, time, plan of the last step}.
  AgentMessage message(const StepInput& input) const;

  //! Every later step() passes its QP to sink (nullptr: none). The sink must outlive the steps.
  void set_qp_sink(QpSink* sink);

  //! A formation change (issue 14): d_i and the neighbours' d_j (in FormationData::neighbours
  //! order) from the next step on. False, and nothing changed, if the count differs from the
  //! neighbours' or a value is not finite. No allocation.
  bool set_displacements(const Eigen::Vector3d& own, std::span<const Eigen::Vector3d> neighbours);
  //! A new Eq. 33 reference r_i(0, 1, 2, ...) of the length given at setup (issue 14: the leader's
  //! path changed). False, and nothing changed, if the length differs or a value is not finite.
  bool set_predefined_reference(std::span<const Eigen::Vector3d> reference);

  const ControllerSettings& settings() const;
  //! The formation data as it is now (the displacements and reference of the latest change).
  const FormationData& formation() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

//! Eq. 33: consensus trajectories from z(0) = x(0) - d by Euler at Tr, sampled every T.
//! adjacency(i, j) != 0 means i receives from j. Returns [agent][step] for steps 0..steps.
//! With a virtual leader (issue 14, Eq. 33 extended): r_i(k+1) = r_i(k) + Tr (sum_j a_ij (r_j - r_i)
//! + g_i (L - r_i) + L') for an informed i (g_i > 0), the uninformed without the last two terms;
//! `leader` (steps + 1) L at the control steps (linear in between, L' its slope), `gains` (n) g_i
//! (0: not informed). An empty leader: Eq. 33 as it stands.
std::vector<std::vector<Eigen::Vector3d>> predefined_references(const Eigen::MatrixXi& adjacency,
                                                                const std::vector<Eigen::Vector3d>& z0,
                                                                double period, double euler_step,
                                                                int steps,
                                                                std::span<const Eigen::Vector3d> leader = {},
                                                                std::span<const double> gains = {});

}  // namespace fmpc
