#include <fmpc/mpc/message.hpp>
#include <fmpc/mpc/settings.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

namespace fmpc {

namespace {

using fields::Field;
using fields::Kind;
using fields::Range;
using S = ControllerSettings;

// Choice names in enum declaration order (fields::Kind::kChoice stores the index).
constexpr std::string_view kFormulations[] = {"robust", "paper"};
constexpr std::string_view kArchitectures[] = {"distributed", "decentralized"};
constexpr std::string_view kPredictions[] = {"plan", "first_input"};
constexpr std::string_view kReferences[] = {"dynamic", "predefined"};
constexpr std::string_view kModes[] = {"none", "hard", "soft", "both"};
constexpr std::string_view kForms[] = {"per_step", "averaged"};
constexpr std::string_view kPlanes[] = {"xy", "xyz"};

template <class E, size_t N>
const char* name_of(E v, const std::string_view (&names)[N]) {
  const auto i = static_cast<size_t>(v);
  return i < N ? names[i].data() : "?";
}

constexpr fields::IntRange kHorizon{1, kMaxHorizon};
constexpr fields::IntRange kCapacity{0, 100000};
constexpr Range kNegative{-fields::kInf, 0.0, false, true};  // (-inf, 0)

// The key is the member's path; the member is s.<path>.
#define FMPC_KEY(m) .key = #m, .member = #m
#define FMPC_REF(m) .ref = [](S & s) { return fields::ref(s.m); }

const Field<S> kFields[] = {
    {.info = {FMPC_KEY(formulation), .kind = Kind::kChoice,
              .doc = "the paper's formulation or ours (docs/controller.md); sets the defaults marked (paper: ...)",
              .flags = fields::kFirst, .choices = kFormulations},
     FMPC_REF(formulation),
     .on_set = [](S& s) { s.apply_formulation_defaults(s.formulation); }},
    {.info = {FMPC_KEY(architecture), .kind = Kind::kChoice, .doc = "Sec. 4.1.1: share plans, or positions only",
              .choices = kArchitectures},
     FMPC_REF(architecture)},
    {.info = {FMPC_KEY(neighbour_prediction), .kind = Kind::kChoice,
              .doc = "how a neighbour's message predicts it: its whole plan, or its first input held (Eq. 13)",
              .choices = kPredictions},
     FMPC_REF(neighbour_prediction)},
    {.info = {FMPC_KEY(reference), .kind = Kind::kChoice, .doc = "Eq. 11 (dynamic) or Eq. 33 (predefined)",
              .choices = kReferences},
     FMPC_REF(reference)},
    {.info = {.key = "dt", .member = "period", .kind = Kind::kNumber, .unit = "s", .doc = "control period T (Eq. 6)",
              .flags = fields::kTopLevel, .range = fields::kPositive},
     FMPC_REF(period)},
    {.info = {FMPC_KEY(prediction_horizon), .kind = Kind::kInteger, .doc = "Hp, in control periods", .ints = kHorizon},
     FMPC_REF(prediction_horizon)},
    {.info = {FMPC_KEY(control_horizon), .kind = Kind::kInteger, .doc = "Hu <= Hp, in control periods", .ints = kHorizon},
     FMPC_REF(control_horizon)},
    {.info = {FMPC_KEY(first_penalized_step), .kind = Kind::kInteger, .doc = "Hw <= Hp: first step of the tracking cost",
              .ints = kHorizon},
     FMPC_REF(first_penalized_step)},
    {.info = {FMPC_KEY(consensus_weight), .kind = Kind::kMapping,
              .doc = "lambda (Eq. 7), or the adaptive lambda of Eq. 34; a number sets min = max",
              .flags = fields::kScalarForm}},
    {.info = {FMPC_KEY(consensus_weight.min), .kind = Kind::kNumber, .doc = "lambda_min (Eq. 34)",
              .flags = fields::kRequired, .range = fields::kPositive},
     FMPC_REF(consensus_weight.min)},
    {.info = {FMPC_KEY(consensus_weight.max), .kind = Kind::kNumber, .doc = "lambda_max >= lambda_min",
              .flags = fields::kRequired, .range = fields::kPositive},
     FMPC_REF(consensus_weight.max)},
    {.info = {FMPC_KEY(consensus_weight.error_threshold), .kind = Kind::kNumber, .unit = "m",
              .doc = "e_r of Eq. 34, > 0 when min != max (unused otherwise)", .range = fields::kNonNegative},
     FMPC_REF(consensus_weight.error_threshold)},
    {.info = {FMPC_KEY(control_weight), .kind = Kind::kNumber, .doc = "gamma (Eq. 7)", .range = fields::kNonNegative},
     FMPC_REF(control_weight)},
    {.info = {.key = "velocity_limit", .member = "velocity_min, velocity_max", .kind = Kind::kBounds, .unit = "m/s",
              .doc = "velocity bounds (A.13), the same on x, y and z", .range = fields::kPositive},
     .ref = [](S& s) { return fields::ref(s.velocity_min, s.velocity_max); }},
    {.info = {.key = "acceleration_limit", .member = "acceleration_min, acceleration_max", .kind = Kind::kBounds,
              .unit = "m/s^2",
              .doc = "input-rate limit, the same on x, y and z: a_min T <= u(k+s) - u(k+s-1) <= a_max T for s = 0..Hu-1, "
                     "u(k-1) the command applied last step (0 at the first); docs/controller.md",
              .flags = fields::kOffWhenInfinite, .range = fields::kPositive, .min_range = kNegative,
              .max_range = fields::kPositive, .default_text = "off"},
     .ref = [](S& s) { return fields::ref(s.acceleration_min, s.acceleration_max); }},
    {.info = {FMPC_KEY(collision), .kind = Kind::kMapping, .doc = "collision avoidance (Sec. 3.2)"}},
    {.info = {FMPC_KEY(collision.constraints), .kind = Kind::kChoice,
              .doc = "hard constraints (Eq. 24-25), soft potential terms (Eq. 26-28), both or none", .choices = kModes},
     FMPC_REF(collision.constraints)},
    {.info = {FMPC_KEY(collision.safety_distance), .kind = Kind::kNumber, .unit = "m", .doc = "D: the smallest distance kept",
              .range = fields::kPositive},
     FMPC_REF(collision.safety_distance)},
    {.info = {FMPC_KEY(collision.gain), .kind = Kind::kNumber, .doc = "k_d (Eq. 26)", .range = fields::kPositive},
     FMPC_REF(collision.gain)},
    {.info = {FMPC_KEY(collision.plane), .kind = Kind::kChoice,
              .doc = "xy: the others are vertical cylinders (Sec. 4); also the plane of every collision metric",
              .choices = kPlanes},
     FMPC_REF(collision.plane)},
    {.info = {FMPC_KEY(collision.sensing_radius), .kind = Kind::kNumber, .unit = "m",
              .doc = "other quadcopters (and obstacles) within it are sensed and avoided",
              .range = fields::kPositiveOrInfinite},
     FMPC_REF(collision.sensing_radius)},
    {.info = {FMPC_KEY(collision.form), .kind = Kind::kChoice,
              .doc = "per_step: at every step of the horizon; averaged: the horizon average (Eq. 19-25)", .choices = kForms},
     FMPC_REF(collision.form)},
    {.info = {FMPC_KEY(collision.soft_range), .kind = Kind::kNumber, .unit = "m",
              .doc = "the soft term acts within D + soft_range only", .range = fields::kPositiveOrInfinite},
     FMPC_REF(collision.soft_range)},
    {.info = {FMPC_KEY(collision.margin), .kind = Kind::kNumber, .unit = "m",
              .doc = "added to D in the hard constraints (a buffer for noise)", .range = fields::kNonNegative},
     FMPC_REF(collision.margin)},
    {.info = {FMPC_KEY(connectivity), .kind = Kind::kMapping, .doc = "connectivity maintenance (Sec. 3.3)"}},
    {.info = {FMPC_KEY(connectivity.constraints), .kind = Kind::kChoice,
              .doc = "hard constraints (Eq. 29), soft potential terms (Eq. 30-32), both or none", .choices = kModes},
     FMPC_REF(connectivity.constraints)},
    {.info = {FMPC_KEY(connectivity.max_distance), .kind = Kind::kNumber, .unit = "m",
              .doc = "E > D: the largest distance a link keeps", .range = fields::kPositive},
     FMPC_REF(connectivity.max_distance)},
    {.info = {FMPC_KEY(connectivity.gain), .kind = Kind::kNumber, .doc = "k_c (Eq. 30)", .range = fields::kPositive},
     FMPC_REF(connectivity.gain)},
    {.info = {FMPC_KEY(connectivity.form), .kind = Kind::kChoice,
              .doc = "per_step: at every step of the horizon; averaged: the horizon average (Eq. 29)", .choices = kForms},
     FMPC_REF(connectivity.form)},
    {.info = {FMPC_KEY(connectivity.soft_range), .kind = Kind::kNumber, .unit = "m",
              .doc = "the soft term acts beyond E - soft_range only", .range = fields::kPositiveOrInfinite},
     FMPC_REF(connectivity.soft_range)},
    {.info = {FMPC_KEY(workspace), .kind = Kind::kMapping, .doc = "a box of hard position bounds"}},
    {.info = {FMPC_KEY(workspace.enabled), .kind = Kind::kFlag, .doc = "the bounds are on",
              .flags = fields::kOnWhenGiven, .default_text = "false; true when `workspace` is given"},
     FMPC_REF(workspace.enabled)},
    {.info = {FMPC_KEY(workspace.min), .kind = Kind::kVector, .unit = "m", .doc = "lower corner, < max",
              .flags = fields::kRequired, .default_text = "**required** while enabled"},
     FMPC_REF(workspace.min), .active = [](const S& s) { return s.workspace.enabled; }},
    {.info = {FMPC_KEY(workspace.max), .kind = Kind::kVector, .unit = "m", .doc = "upper corner",
              .flags = fields::kRequired, .default_text = "**required** while enabled"},
     FMPC_REF(workspace.max), .active = [](const S& s) { return s.workspace.enabled; }},
    {.info = {FMPC_KEY(deadlock), .kind = Kind::kMapping, .doc = "right-hand-rule deadlock breaking", .flags = fields::kExtra}},
    {.info = {FMPC_KEY(deadlock.enabled), .kind = Kind::kFlag, .doc = "deadlock breaking on", .flags = fields::kExtra},
     FMPC_REF(deadlock.enabled)},
    {.info = {FMPC_KEY(deadlock.shift), .kind = Kind::kNumber,
              .doc = "fraction of the distance to the reference shifted to the right", .flags = fields::kExtra,
              .range = fields::kNonNegative},
     FMPC_REF(deadlock.shift)},
    {.info = {FMPC_KEY(deadlock.activation_range), .kind = Kind::kNumber, .unit = "m",
              .doc = "active while another quadcopter is within D + this", .flags = fields::kExtra,
              .range = fields::kNonNegative},
     FMPC_REF(deadlock.activation_range)},
    {.info = {FMPC_KEY(deadlock.error_threshold), .kind = Kind::kNumber, .unit = "m",
              .doc = "and while the formation error exceeds this", .flags = fields::kExtra, .range = fields::kNonNegative},
     FMPC_REF(deadlock.error_threshold)},
    {.info = {FMPC_KEY(max_neighbours), .kind = Kind::kInteger, .doc = "capacity: graph neighbours",
              .flags = fields::kExtra, .ints = kCapacity},
     FMPC_REF(max_neighbours)},
    {.info = {FMPC_KEY(max_sensed), .kind = Kind::kInteger,
              .doc = "capacity: other quadcopters avoided, nearest first (neighbours included)", .flags = fields::kExtra,
              .ints = kCapacity},
     FMPC_REF(max_sensed)},
    {.info = {FMPC_KEY(max_obstacles), .kind = Kind::kInteger, .doc = "capacity: obstacles considered per step, nearest first",
              .flags = fields::kExtra, .ints = kCapacity},
     FMPC_REF(max_obstacles)},
    {.info = {FMPC_KEY(fast_path), .kind = Kind::kFlag,
              .doc = "the exact speed-ups: skip the solver when the unconstrained optimum is feasible, screen far rows; "
                     "false: every row to the solver every step",
              .flags = fields::kExtra},
     FMPC_REF(fast_path)},
};

#undef FMPC_KEY
#undef FMPC_REF

std::string num(double v) { return fields::number_text(v); }

//! Hu and Hw count steps of the prediction horizon.
std::string within_prediction_horizon(int steps, const S& s) {
  return steps <= s.prediction_horizon ? std::string()
                                       : std::to_string(steps) + " must not exceed controller.prediction_horizon (" +
                                             std::to_string(s.prediction_horizon) + ")";
}

const fields::Relation<S> kRelations[] = {
    {"control_horizon", [](const S& s) { return within_prediction_horizon(s.control_horizon, s); }},
    {"first_penalized_step", [](const S& s) { return within_prediction_horizon(s.first_penalized_step, s); }},
    {"consensus_weight.max",
     [](const S& s) {
       const auto& w = s.consensus_weight;
       return w.max >= w.min ? std::string() : num(w.max) + " must not be less than min (" + num(w.min) + ")";
     }},
    {"consensus_weight",
     [](const S& s) {  // Eq. 34 divides by e_r
       const auto& w = s.consensus_weight;
       return w.max == w.min || w.error_threshold > 0.0 ? std::string()
                                                        : std::string("error_threshold (> 0) is required when min != max (Eq. 34)");
     }},
    {"connectivity.max_distance",
     [](const S& s) {
       return s.connectivity.max_distance > s.collision.safety_distance
                  ? std::string()
                  : num(s.connectivity.max_distance) + " must be greater than controller.collision.safety_distance (" +
                        num(s.collision.safety_distance) + ")";
     }},
    {"workspace.min",
     [](const S& s) {
       if (!s.workspace.enabled) return std::string();
       for (int a = 0; a < 3; ++a)
         if (!(s.workspace.min[a] < s.workspace.max[a]))
           return num(s.workspace.min[a]) + " must be less than controller.workspace.max (" + num(s.workspace.max[a]) +
                  ") on axis " + "xyz"[a];
       return std::string();
     }},
};

}  // namespace

std::span<const fields::Field<ControllerSettings>> controller_fields() { return kFields; }
std::span<const fields::Relation<ControllerSettings>> controller_relations() { return kRelations; }

const fields::Field<ControllerSettings>& controller_field(std::string_view key) {
  for (const auto& f : kFields)
    if (f.info.key == key) return f;
  throw std::out_of_range("controller_field: no key '" + std::string(key) + "'");
}

const char* to_string(Formulation v) { return name_of(v, kFormulations); }
const char* to_string(Architecture v) { return name_of(v, kArchitectures); }
const char* to_string(NeighbourPrediction v) { return name_of(v, kPredictions); }
const char* to_string(ReferenceKind v) { return name_of(v, kReferences); }
const char* to_string(DistanceForm v) { return name_of(v, kForms); }
const char* to_string(Plane v) { return name_of(v, kPlanes); }
const char* to_string(ConstraintMode v) { return name_of(v, kModes); }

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

void ControllerSettings::validate() const { fields::check<S>(kFields, kRelations, *this, "controller."); }

bool ControllerSettings::rate_limited() const {
  return acceleration_min.array().isFinite().any() || acceleration_max.array().isFinite().any();
}

}  // namespace fmpc
