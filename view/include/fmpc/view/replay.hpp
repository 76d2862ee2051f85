// view/: the browser replay of a run folder (`fmpc view DIR`): reads what `fmpc run` and
// `fmpc launch` write (trajectory.csv, scenario.yaml, summary.json, vehicles.csv of rigid bodies,
// predicted.f32 of the controllers' plans), encodes it compactly and writes one self-contained
// replay.html: the three.js scene of viewer/ (bundled at build time and embedded in this library),
// the data inlined, nothing fetched when it opens. Uses sim/ (scenarios, predicted.f32); used by apps/.
#pragma once

#include <fmpc/sim/predicted.hpp>
#include <fmpc/sim/scenario.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace fmpc::view {

//! One run folder, read back. Positions are kept as the integers trajectory.csv writes
//! (micrometres, 6 decimals), so the replay shows exactly the recorded values.
struct RunData {
  std::string dir;
  sim::Scenario scenario;              //!< the resolved scenario.yaml
  std::string summary_json;            //!< summary.json as written ("" if absent)
  int agents = 0;                      //!< n
  std::vector<int> step;               //!< (records) control step k of each record
  std::vector<double> time;            //!< (records) t_k [s]
  std::vector<std::int64_t> position_um;  //!< (records x n x 3) x_i(k) [um]
  std::vector<std::uint8_t> status;    //!< (records x n) 0 optimal, 1 relaxed, 2 fallback, 3 uncontrolled
  std::vector<float> attitude;         //!< (records x n x 4) unit quaternion w, x, y, z; empty without vehicles.csv
  sim::PredictedPlans plans;           //!< predicted.f32; xyz empty without it (or when not read)
  std::string plans_note;              //!< why the plans were not read, if they were not
  int records() const { return static_cast<int>(step.size()); }
};

struct ReplayOptions {
  //! Predicted plans in the page: "auto" (when they encode to at most plan_budget_mb), "all", "none".
  std::string plans = "auto";
  double plan_budget_mb = 20.0;  //!< [MB] of encoded plans that "auto" accepts
  //! Trail length shown at first [s] (the page has a control for it).
  double trail_seconds = 5.0;
};

//! Reads DIR/trajectory.csv and DIR/scenario.yaml (required), summary.json, vehicles.csv and
//! predicted.f32 (when present; not read when `options` would leave the plans out whatever they
//! hold: --plans none, or at least one byte a value already over the budget). Throws
//! std::invalid_argument "FILE:LINE: problem" on bad input.
RunData read_run(const std::string& dir, const ReplayOptions& options = {});

//! What replay_html put in, for the command's message.
struct ReplayReport {
  std::size_t bytes = 0;            //!< size of the HTML
  std::size_t data_bytes = 0;       //!< of which the run's data (base64)
  bool plans_included = false;
  std::string plans_note;           //!< why plans are missing, if they are
};

//! The page's per-record panel series: minimum pairwise distance in the collision plane and the
//! longest graph link (3-D) [m]; NaN where undefined (one quadcopter, no links).
struct RecordMetrics {
  std::vector<float> min_distance, longest_link;
};
RecordMetrics record_metrics(const RunData& run);

//! The self-contained page.
std::string replay_html(const RunData& run, const ReplayOptions& options = {}, ReplayReport* report = nullptr);

//! read_run + replay_html, written to `out` through a temporary file and a rename.
ReplayReport write_replay(const std::string& dir, const std::string& out, const ReplayOptions& options = {});

}  // namespace fmpc::view
