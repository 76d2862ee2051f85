// Reading a run folder back (view/include/fmpc/view/replay.hpp: read_run).
#include <fmpc/view/replay.hpp>

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string_view>

namespace fmpc::view {

namespace {

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::invalid_argument(path + ": cannot read");
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

//! A CSV file read line by line, its columns found by header name.
class Csv {
 public:
  Csv(std::string path, std::string text) : path_(std::move(path)), text_(std::move(text)) {
    std::string_view header;
    if (!next(header)) fail("empty file");
    for (std::size_t b = 0; b <= header.size();) {
      std::size_t e = header.find(',', b);
      if (e == std::string_view::npos) e = header.size();
      names_.emplace_back(header.substr(b, e - b));
      b = e + 1;
    }
  }
  //! Index of column `name`; fails naming it when the header lacks it.
  int column(const std::string& name) const {
    const auto it = std::find(names_.begin(), names_.end(), name);
    if (it == names_.end()) {
      std::string have;
      for (const auto& n : names_) have += (have.empty() ? "" : ",") + n;
      throw std::invalid_argument(path_ + ":1: no column '" + name + "' (header: " + have + ")");
    }
    return static_cast<int>(it - names_.begin());
  }
  //! Splits the next non-empty line into fields; false at the end.
  bool row() {
    std::string_view line;
    do {
      if (!next(line)) return false;
    } while (line.empty());
    fields_.clear();
    for (std::size_t b = 0; b <= line.size();) {
      std::size_t e = line.find(',', b);
      if (e == std::string_view::npos) e = line.size();
      fields_.push_back(line.substr(b, e - b));
      b = e + 1;
    }
    if (fields_.size() != names_.size())
      fail(std::to_string(fields_.size()) + " fields, the header has " + std::to_string(names_.size()));
    return true;
  }
  std::string_view field(int c) const { return fields_[static_cast<std::size_t>(c)]; }
  double number(int c) const {
    const std::string_view f = field(c);
    double v = 0.0;
    const auto r = std::from_chars(f.data(), f.data() + f.size(), v);
    if (r.ec != std::errc() || r.ptr != f.data() + f.size() || !std::isfinite(v))
      fail("column " + names_[static_cast<std::size_t>(c)] + ": '" + std::string(f) + "' is not a finite number");
    return v;
  }
  long integer(int c) const {
    const std::string_view f = field(c);
    long v = 0;
    const auto r = std::from_chars(f.data(), f.data() + f.size(), v);
    if (r.ec != std::errc() || r.ptr != f.data() + f.size())
      fail("column " + names_[static_cast<std::size_t>(c)] + ": '" + std::string(f) + "' is not an integer");
    return v;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw std::invalid_argument(path_ + ":" + std::to_string(line_) + ": " + what);
  }

 private:
  bool next(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    std::size_t e = text_.find('\n', pos_);
    if (e == std::string::npos) e = text_.size();
    line = std::string_view(text_).substr(pos_, e - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = e + 1;
    ++line_;
    return true;
  }
  std::string path_, text_;
  std::size_t pos_ = 0;
  long line_ = 0;
  std::vector<std::string> names_;
  std::vector<std::string_view> fields_;
};

std::uint8_t status_code(std::string_view s) {
  if (s == "optimal") return 0;
  if (s == "relaxed") return 1;
  if (s == "fallback") return 2;
  if (s == "uncontrolled") return 3;
  return 255;
}

constexpr double kMaxCoordinate = 1e6;  //!< [m] beyond it a position is no quadcopter's

void read_trajectory(RunData& run, const std::string& path) {
  Csv csv(path, slurp(path));
  const int c_step = csv.column("step"), c_t = csv.column("t"), c_agent = csv.column("agent");
  const int c_x = csv.column("x"), c_y = csv.column("y"), c_z = csv.column("z"), c_status = csv.column("status");
  const int n = run.agents;
  int expected = 0;  // next agent id within the current record
  while (csv.row()) {
    const long step = csv.integer(c_step);
    const long agent = csv.integer(c_agent);
    if (agent != expected)
      csv.fail("agent " + std::to_string(agent) + " where " + std::to_string(expected) +
               " was expected (rows ordered by step, then agent 0.." + std::to_string(n - 1) + " as scenario.yaml has)");
    if (agent == 0) {
      if (!run.step.empty() && step <= run.step.back())
        csv.fail("step " + std::to_string(step) + " after step " + std::to_string(run.step.back()));
      run.step.push_back(static_cast<int>(step));
      run.time.push_back(csv.number(c_t));
    } else if (step != run.step.back()) {
      csv.fail("step " + std::to_string(step) + " in the middle of step " + std::to_string(run.step.back()));
    }
    for (const int c : {c_x, c_y, c_z}) {
      const double v = csv.number(c);
      if (std::abs(v) > kMaxCoordinate) csv.fail("position " + std::string(csv.field(c)) + " beyond 1e6 m");
      run.position_um.push_back(std::llround(v * 1e6));  // trajectory.csv has 6 decimals: exact
    }
    const std::uint8_t st = status_code(csv.field(c_status));
    if (st == 255) csv.fail("status '" + std::string(csv.field(c_status)) + "' is not optimal, relaxed, fallback or uncontrolled");
    run.status.push_back(st);
    expected = agent + 1 == n ? 0 : static_cast<int>(agent) + 1;
  }
  if (expected != 0) csv.fail("the last step has " + std::to_string(expected) + " of " + std::to_string(n) + " quadcopters");
  if (run.step.empty()) csv.fail("no rows");
}

//! vehicles.csv of the rigid-body plant: one row per quadcopter per control step (its `step`
//! column); the attitude of each trajectory record is taken from the row of the same step.
void read_vehicles(RunData& run, const std::string& path) {
  Csv csv(path, slurp(path));
  const int c_step = csv.column("step"), c_agent = csv.column("agent");
  const int c_q[4] = {csv.column("qw"), csv.column("qx"), csv.column("qy"), csv.column("qz")};
  const int n = run.agents;
  std::vector<int> record_of;  // control step -> record index, -1 if not recorded
  for (int r = 0; r < run.records(); ++r) {
    const int k = run.step[static_cast<std::size_t>(r)];
    if (k >= static_cast<int>(record_of.size())) record_of.resize(static_cast<std::size_t>(k) + 1, -1);
    record_of[static_cast<std::size_t>(k)] = r;
  }
  run.attitude.assign(static_cast<std::size_t>(run.records()) * n * 4, 0.0f);
  for (std::size_t i = 0; i < run.attitude.size(); i += 4) run.attitude[i] = 1.0f;  // level until read
  std::vector<char> seen(static_cast<std::size_t>(run.records()) * n, 0);
  while (csv.row()) {
    const long k = csv.integer(c_step), i = csv.integer(c_agent);
    if (i < 0 || i >= n) csv.fail("agent " + std::to_string(i) + " not in 0.." + std::to_string(n - 1));
    if (k < 0 || k >= static_cast<long>(record_of.size()) || record_of[static_cast<std::size_t>(k)] < 0) continue;
    const std::size_t slot = static_cast<std::size_t>(record_of[static_cast<std::size_t>(k)]) * n + static_cast<std::size_t>(i);
    double q[4], norm = 0.0;
    for (int a = 0; a < 4; ++a) {
      q[a] = csv.number(c_q[a]);
      norm += q[a] * q[a];
    }
    norm = std::sqrt(norm);
    if (norm < 0.5 || norm > 1.5) csv.fail("quaternion of norm " + std::to_string(norm) + " (a unit quaternion expected)");
    for (int a = 0; a < 4; ++a) run.attitude[slot * 4 + static_cast<std::size_t>(a)] = static_cast<float>(q[a] / norm);
    seen[slot] = 1;
  }
  const auto missing = std::count(seen.begin(), seen.end(), 0);
  if (missing > 0)
    throw std::invalid_argument(path + ": no attitude for " + std::to_string(missing) + " of " + std::to_string(seen.size()) +
                                " quadcopter-steps of trajectory.csv");
}

}  // namespace

RunData read_run(const std::string& dir, const ReplayOptions& options) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(dir)) throw std::invalid_argument(dir + ": not a folder");
  const std::string traj = dir + "/trajectory.csv", scen = dir + "/scenario.yaml";
  for (const auto& f : {traj, scen})
    if (!fs::exists(f)) throw std::invalid_argument(dir + ": not a run folder (no " + fs::path(f).filename().string() + "; fmpc run and fmpc launch write one)");
  RunData run;
  run.dir = dir;
  run.scenario = sim::load_scenario(scen);  // ScenarioError: an invalid_argument naming file and key
  run.agents = run.scenario.size();
  read_trajectory(run, traj);
  if (fs::exists(dir + "/summary.json")) run.summary_json = slurp(dir + "/summary.json");
  if (fs::exists(dir + "/vehicles.csv")) read_vehicles(run, dir + "/vehicles.csv");
  if (fs::exists(dir + "/predicted.f32") && options.plans != "none") {
    try {
      run.plans = sim::read_predicted(dir + "/predicted.f32", true);
      // Each value takes one varint byte at least, and base64 adds a third.
      const double least_mb = 4.0 / 3.0 * static_cast<double>(run.plans.records()) * run.plans.agents * run.plans.horizon * 3 / 1e6;
      if (options.plans == "all" || least_mb <= options.plan_budget_mb) run.plans = sim::read_predicted(dir + "/predicted.f32");
      else {
        char note[160];
        std::snprintf(note, sizeof note, "left out: at least %.1f MB encoded, more than %.1f MB (--plans all includes them)", least_mb,
                      options.plan_budget_mb);
        run.plans_note = note;
      }
    } catch (const std::runtime_error& e) {
      throw std::invalid_argument(e.what());
    }
    if (run.plans.agents != run.agents)
      throw std::invalid_argument(dir + "/predicted.f32: " + std::to_string(run.plans.agents) + " quadcopters, scenario.yaml has " +
                                  std::to_string(run.agents));
  }
  return run;
}

}  // namespace fmpc::view
