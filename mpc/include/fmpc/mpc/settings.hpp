// Settings of one quadcopter's controller. Defaults are the robust formulation (our default);
// apply_formulation_defaults(kPaper) gives the paper's. controller_fields() is their one field
// list (key, member, kind, range, unit, meaning): scenario files, their writer, the docs' key
// table and validate() all read it. validate() names the field and the value.
#pragma once

#include <fmpc/mpc/fields.hpp>

#include <Eigen/Core>
#include <limits>
#include <string>

namespace fmpc {

enum class Formulation { kRobust, kPaper };
enum class Architecture { kDistributed, kDecentralized };     //!< Sec. 4.1.1
enum class NeighbourPrediction { kPlan, kFirstInput };        //!< kFirstInput = Eq. 13
enum class ReferenceKind { kDynamic, kPredefined };           //!< Eq. 11-17 / Eq. 33
enum class ConstraintMode { kNone, kHard, kSoft, kBoth };
enum class DistanceForm { kPerStep, kAveraged };              //!< kAveraged = Eq. 19-25, 29
enum class Plane { kXY, kXYZ };                               //!< kXY: others are vertical cylinders (Sec. 4)

struct ConsensusWeight {
  double min = 10.0;              //!< lambda_min (Eq. 34); equal to max for a constant lambda
  double max = 10.0;              //!< lambda_max
  double error_threshold = 0.0;   //!< e_r [m]; used only when min != max
};

struct CollisionSettings {
  ConstraintMode constraints = ConstraintMode::kBoth;
  double safety_distance = 0.5;   //!< D [m]
  double gain = 10.0;             //!< k_d (Eq. 26)
  Plane plane = Plane::kXY;
  double sensing_radius = std::numeric_limits<double>::infinity();  //!< [m] others avoided within it
  DistanceForm form = DistanceForm::kPerStep;
  double soft_range = 0.5;        //!< [m] potential acts within D + soft_range only (robust)
  double margin = 0.05;           //!< [m] added to D in the hard constraints (noise buffer)
};

struct ConnectivitySettings {
  ConstraintMode constraints = ConstraintMode::kBoth;
  double max_distance = 3.0;      //!< E [m]
  double gain = 1.0;              //!< k_c (Eq. 30)
  DistanceForm form = DistanceForm::kPerStep;
  double soft_range = 0.5;        //!< [m] potential acts beyond E - soft_range only (robust)
};

struct WorkspaceSettings {
  bool enabled = false;
  Eigen::Vector3d min = Eigen::Vector3d::Constant(-1e3);  //!< [m]
  Eigen::Vector3d max = Eigen::Vector3d::Constant(1e3);   //!< [m]
};

//! Right-hand-rule deadlock breaking (robust formulation, beyond the paper).
struct DeadlockSettings {
  bool enabled = true;
  double shift = 0.3;             //!< fraction of the distance to the reference shifted to the right
  double activation_range = 1.0;  //!< [m] active while another quadcopter is within D + this
  double error_threshold = 0.2;   //!< [m] and while the formation error exceeds this
};

struct ControllerSettings {
  Formulation formulation = Formulation::kRobust;
  Architecture architecture = Architecture::kDistributed;
  NeighbourPrediction neighbour_prediction = NeighbourPrediction::kPlan;
  ReferenceKind reference = ReferenceKind::kDynamic;
  double period = 0.1;            //!< T [s] (Eq. 6)
  int prediction_horizon = 15;    //!< Hp
  int control_horizon = 10;       //!< Hu <= Hp
  int first_penalized_step = 1;   //!< Hw in [1, Hp]
  ConsensusWeight consensus_weight;  //!< lambda (Eq. 7, 34)
  double control_weight = 1.0;    //!< gamma (Eq. 7)
  Eigen::Vector3d velocity_min = Eigen::Vector3d::Constant(-3.0);  //!< [m/s] (A.13)
  Eigen::Vector3d velocity_max = Eigen::Vector3d::Constant(3.0);   //!< [m/s]
  //! Input-rate (acceleration) limit, per axis [m/s^2]: a_min T <= u(k+s) - u(k+s-1) <= a_max T,
  //! s = 0..Hu-1, u(k-1) the command applied last step. Infinite (the default): no rows.
  Eigen::Vector3d acceleration_min = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  Eigen::Vector3d acceleration_max = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  CollisionSettings collision;
  ConnectivitySettings connectivity;
  WorkspaceSettings workspace;
  DeadlockSettings deadlock;
  int max_neighbours = 16;        //!< capacity: graph neighbours
  int max_sensed = 16;            //!< capacity: other quadcopters avoided (neighbours included)
  int max_obstacles = 16;         //!< capacity: obstacles considered per step (nearest first)
  //! Exact speed-ups (issue 4): skip the solver when the unconstrained optimum is feasible, hand it
  //! only rows near activity (checking every row at the solution). false: every row, every step.
  bool fast_path = true;

  //! Sets the formulation and the defaults that follow from it (prediction, forms, ranges, margin,
  //! deadlock breaking). Keys set explicitly afterwards override them.
  void apply_formulation_defaults(Formulation f);
  //! For settings built in code: every key of controller_fields() and every relation of
  //! controller_relations(). Throws std::invalid_argument("controller.<key>: <value> <problem>").
  void validate() const;
  //! True if any acceleration bound is finite (the rate rows exist).
  bool rate_limited() const;
  //! The robust formulation's plans end at rest after Hu steps (issue 13: a plan the next step
  //! can always fall back to, and no self-sustaining drift of the distributed consensus); the
  //! paper's hold their last input to Hp (Eq. 8). terms::Horizon::rest.
  bool plans_end_at_rest() const { return formulation == Formulation::kRobust; }
};

//! Every key of the settings, in the order files are written: its path below `controller.` in a
//! scenario file (kTopLevel: at the file's top level), member, kind, range, unit and meaning.
std::span<const fields::Field<ControllerSettings>> controller_fields();
//! The rules across keys (Hu <= Hp, Hw <= Hp, lambda_min <= lambda_max, E > D, the workspace box).
std::span<const fields::Relation<ControllerSettings>> controller_relations();
//! The entry of `key` ("collision.margin"); throws std::out_of_range if there is none.
const fields::Field<ControllerSettings>& controller_field(std::string_view key);

const char* to_string(Formulation);
const char* to_string(Architecture);
const char* to_string(NeighbourPrediction);
const char* to_string(ReferenceKind);
const char* to_string(ConstraintMode);
const char* to_string(DistanceForm);
const char* to_string(Plane);

}  // namespace fmpc
