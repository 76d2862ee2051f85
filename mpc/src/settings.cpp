#include <fmpc/mpc/settings.hpp>

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace fmpc {

const char* to_string(Formulation v) { return v == Formulation::kRobust ? "robust" : "paper"; }
const char* to_string(Architecture v) { return v == Architecture::kDistributed ? "distributed" : "decentralized"; }
const char* to_string(NeighbourPrediction v) { return v == NeighbourPrediction::kPlan ? "plan" : "first_input"; }
const char* to_string(ReferenceKind v) { return v == ReferenceKind::kDynamic ? "dynamic" : "predefined"; }
const char* to_string(DistanceForm v) { return v == DistanceForm::kPerStep ? "per_step" : "averaged"; }
const char* to_string(Plane v) { return v == Plane::kXY ? "xy" : "xyz"; }
const char* to_string(ConstraintMode v) {
  switch (v) {
    case ConstraintMode::kNone: return "none";
    case ConstraintMode::kHard: return "hard";
    case ConstraintMode::kSoft: return "soft";
    case ConstraintMode::kBoth: return "both";
  }
  return "?";
}

void ControllerSettings::apply_formulation_defaults(Formulation f) {
  formulation = f;
  const bool robust = f == Formulation::kRobust;
  const double inf = std::numeric_limits<double>::infinity();
  neighbour_prediction = robust ? NeighbourPrediction::kPlan : NeighbourPrediction::kFirstInput;
  collision.form = robust ? DistanceForm::kPerStep : DistanceForm::kAveraged;
  connectivity.form = robust ? DistanceForm::kPerStep : DistanceForm::kAveraged;
  collision.soft_range = robust ? 0.5 : inf;
  connectivity.soft_range = robust ? 0.5 : inf;
  collision.margin = robust ? 0.05 : 0.0;
  deadlock.enabled = robust;
}

namespace {
[[noreturn]] void fail(const std::string& field, double value, const std::string& problem) {
  std::ostringstream s;
  s << "controller." << field << ": " << value << " " << problem;
  throw std::invalid_argument(s.str());
}
void finite(const std::string& field, double v) {
  if (!std::isfinite(v)) fail(field, v, "must be finite");
}
void positive(const std::string& field, double v) {
  finite(field, v);
  if (!(v > 0.0)) fail(field, v, "must be greater than 0");
}
void non_negative(const std::string& field, double v) {
  finite(field, v);
  if (!(v >= 0.0)) fail(field, v, "must not be negative");
}
}  // namespace

void ControllerSettings::validate() const {
  positive("dt", period);
  if (prediction_horizon < 1 || prediction_horizon > 50)
    fail("prediction_horizon", prediction_horizon, "must be in [1, 50]");
  if (control_horizon < 1 || control_horizon > prediction_horizon)
    fail("control_horizon", control_horizon,
         "must be in [1, prediction_horizon (" + std::to_string(prediction_horizon) + ")]");
  if (first_penalized_step < 1 || first_penalized_step > prediction_horizon)
    fail("first_penalized_step", first_penalized_step,
         "must be in [1, prediction_horizon (" + std::to_string(prediction_horizon) + ")]");
  positive("consensus_weight.min", consensus_weight.min);
  positive("consensus_weight.max", consensus_weight.max);
  if (consensus_weight.max < consensus_weight.min)
    fail("consensus_weight.max", consensus_weight.max, "must not be less than consensus_weight.min");
  if (consensus_weight.max != consensus_weight.min) positive("consensus_weight.error_threshold", consensus_weight.error_threshold);
  non_negative("control_weight", control_weight);
  for (int a = 0; a < 3; ++a) {
    finite("velocity_limit", velocity_min[a]);
    finite("velocity_limit", velocity_max[a]);
    if (!(velocity_min[a] < velocity_max[a]))
      fail("velocity_limit", velocity_min[a], "(minimum) must be less than the maximum " + std::to_string(velocity_max[a]));
  }
  for (int a = 0; a < 3; ++a) {
    // Infinite means no limit on that axis and direction; a finite bound must leave u(k-1) feasible.
    if (std::isnan(acceleration_max[a]) || !(acceleration_max[a] > 0.0))
      fail("acceleration_limit", acceleration_max[a], "(maximum) must be greater than 0");
    if (std::isnan(acceleration_min[a]) || !(acceleration_min[a] < 0.0))
      fail("acceleration_limit", acceleration_min[a], "(minimum) must be less than 0");
  }
  positive("collision.safety_distance", collision.safety_distance);
  positive("collision.gain", collision.gain);
  if (!(collision.sensing_radius > 0.0) || std::isnan(collision.sensing_radius))
    fail("collision.sensing_radius", collision.sensing_radius, "must be greater than 0");
  if (!(collision.soft_range > 0.0) || std::isnan(collision.soft_range))
    fail("collision.soft_range", collision.soft_range, "must be greater than 0");
  non_negative("collision.margin", collision.margin);
  positive("connectivity.max_distance", connectivity.max_distance);
  if (!(connectivity.max_distance > collision.safety_distance))
    fail("connectivity.max_distance", connectivity.max_distance,
         "must be greater than controller.collision.safety_distance (" + std::to_string(collision.safety_distance) + ")");
  positive("connectivity.gain", connectivity.gain);
  if (!(connectivity.soft_range > 0.0) || std::isnan(connectivity.soft_range))
    fail("connectivity.soft_range", connectivity.soft_range, "must be greater than 0");
  if (workspace.enabled) {
    for (int a = 0; a < 3; ++a) {
      finite("workspace.min", workspace.min[a]);
      finite("workspace.max", workspace.max[a]);
      if (!(workspace.min[a] < workspace.max[a]))
        fail("workspace.min", workspace.min[a], "must be less than workspace.max " + std::to_string(workspace.max[a]));
    }
  }
  non_negative("deadlock.shift", deadlock.shift);
  non_negative("deadlock.activation_range", deadlock.activation_range);
  non_negative("deadlock.error_threshold", deadlock.error_threshold);
  if (max_neighbours < 0) fail("max_neighbours", max_neighbours, "must not be negative");
  if (max_sensed < 0) fail("max_sensed", max_sensed, "must not be negative");
  if (max_obstacles < 0) fail("max_obstacles", max_obstacles, "must not be negative");
}

bool ControllerSettings::rate_limited() const {
  return acceleration_min.array().isFinite().any() || acceleration_max.array().isFinite().any();
}

}  // namespace fmpc
