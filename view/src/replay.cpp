// The replay page: the run's data encoded (encode.hpp) and inlined into the embedded template
// with the embedded script (assets.hpp). The page's side of the format is viewer/src/decode.js.
#include <fmpc/view/replay.hpp>

#include "assets.hpp"
#include "encode.hpp"

#include <fmpc/sim/metrics.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace fmpc::view {

namespace {

using nlohmann::ordered_json;

std::vector<std::pair<int, int>> undirected_edges(const sim::Scenario& sc) {
  std::vector<std::pair<int, int>> edges;
  const int n = sc.size();
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      if (sc.adjacency(i, j) != 0 || sc.adjacency(j, i) != 0) edges.emplace_back(i, j);
  return edges;
}

ordered_json vec(const Eigen::Vector3d& v) { return ordered_json::array({v.x(), v.y(), v.z()}); }

ordered_json obstacle_json(const Obstacle& o) {
  switch (o.type) {
    case Obstacle::Type::kSphere: return {{"type", "sphere"}, {"center", vec(o.center)}, {"radius", o.radius}};
    case Obstacle::Type::kCylinder: return {{"type", "cylinder"}, {"center", vec(o.center)}, {"radius", o.radius}};
    case Obstacle::Type::kBox: return {{"type", "box"}, {"min", vec(o.min)}, {"max", vec(o.max)}};
  }
  return {};
}

//! Appends `bytes` to the blob at a 4-byte boundary; returns {offset, length} for the page.
ordered_json append(std::vector<std::uint8_t>& blob, const std::vector<std::uint8_t>& bytes) {
  while (blob.size() % 4) blob.push_back(0);
  const std::size_t offset = blob.size();
  blob.insert(blob.end(), bytes.begin(), bytes.end());
  return {{"offset", offset}, {"length", bytes.size()}};
}

template <class T>
std::vector<std::uint8_t> raw_bytes(const std::vector<T>& v) {
  std::vector<std::uint8_t> b(v.size() * sizeof(T));
  if (!v.empty()) std::memcpy(b.data(), v.data(), b.size());
  return b;
}

//! Positions: per quadcopter, per axis, the series over records in delta2 (micrometres).
std::vector<std::uint8_t> encode_positions(const RunData& run) {
  std::vector<std::uint8_t> out;
  out.reserve(run.position_um.size() * 2);
  std::vector<std::int64_t> series(static_cast<std::size_t>(run.records()));
  for (int i = 0; i < run.agents; ++i)
    for (int a = 0; a < 3; ++a) {
      for (int r = 0; r < run.records(); ++r)
        series[static_cast<std::size_t>(r)] = run.position_um[(static_cast<std::size_t>(r) * run.agents + i) * 3 + a];
      detail::put_delta2(out, series);
    }
  return out;
}

//! Statuses, record-major, run-length: (value byte, run length varint) pairs.
std::vector<std::uint8_t> encode_status(const RunData& run) {
  std::vector<std::uint8_t> out;
  for (std::size_t b = 0; b < run.status.size();) {
    std::size_t e = b;
    while (e < run.status.size() && run.status[e] == run.status[b]) ++e;
    out.push_back(run.status[b]);
    detail::put_varint(out, e - b);
    b = e;
  }
  return out;
}

//! Attitudes as int16 (q * 32767), record-major, w x y z.
std::vector<std::uint8_t> encode_attitude(const RunData& run) {
  std::vector<std::int16_t> q(run.attitude.size());
  for (std::size_t k = 0; k < q.size(); ++k)
    q[k] = static_cast<std::int16_t>(std::lround(std::clamp(run.attitude[k], -1.0f, 1.0f) * 32767.0f));
  return raw_bytes(q);
}

//! Predicted plans of the records that have one: per plan, per quadcopter, per axis, the Hp
//! points as zigzag varint steps in millimetres from the recorded position x(k).
std::vector<std::uint8_t> encode_plans(const RunData& run, std::vector<int>& plan_records) {
  std::vector<std::uint8_t> out;
  const auto& p = run.plans;
  const int n = run.agents, hp = p.horizon;
  int r = 0;
  for (int pr = 0; pr < p.records(); ++pr) {
    const int k = p.step[static_cast<std::size_t>(pr)];
    while (r < run.records() && run.step[static_cast<std::size_t>(r)] < k) ++r;
    if (r >= run.records() || run.step[static_cast<std::size_t>(r)] != k) continue;  // not a recorded step
    plan_records.push_back(r);
    const float* block = p.xyz.data() + static_cast<std::size_t>(pr) * n * hp * 3;
    for (int i = 0; i < n; ++i)
      for (int a = 0; a < 3; ++a) {
        // x(k) in whole millimetres, rounded half away from zero in integers (decode.js does the same).
        const std::int64_t um = run.position_um[(static_cast<std::size_t>(r) * n + i) * 3 + a];
        std::int64_t prev = (um < 0 ? -1 : 1) * ((std::abs(um) + 500) / 1000);
        for (int s = 0; s < hp; ++s) {
          const double v = block[(static_cast<std::size_t>(i) * hp + s) * 3 + a];
          const std::int64_t q = std::isfinite(v) ? std::llround(std::clamp(v, -1e6, 1e6) * 1e3) : prev;
          detail::put_varint(out, detail::zigzag(q - prev));
          prev = q;
        }
      }
  }
  return out;
}

std::string html_escape(const std::string& s) {
  std::string o;
  for (const char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

//! JSON safe inside a <script> element: no '<' at all (only strings can hold one).
std::string script_json(const ordered_json& j) {
  const std::string s = j.dump();
  std::string o;
  o.reserve(s.size());
  for (const char c : s) {
    if (c == '<')
      o += "\\u003c";
    else
      o += c;
  }
  return o;
}

void replace_once(std::string& text, const std::string& marker, const std::string& with) {
  const auto at = text.find(marker);
  if (at == std::string::npos) throw std::logic_error("replay template has no " + marker);
  text.replace(at, marker.size(), with);
}

}  // namespace

RecordMetrics record_metrics(const RunData& run) {
  RecordMetrics m;
  const int n = run.agents;
  const bool planar = run.scenario.planar();
  const auto edges = undirected_edges(run.scenario);
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  std::vector<Eigen::Vector3d> x(static_cast<std::size_t>(n));
  std::vector<int> order(static_cast<std::size_t>(n));
  for (int r = 0; r < run.records(); ++r) {
    for (int i = 0; i < n; ++i) {
      const std::int64_t* p = &run.position_um[(static_cast<std::size_t>(r) * n + i) * 3];
      x[static_cast<std::size_t>(i)] = Eigen::Vector3d(static_cast<double>(p[0]), static_cast<double>(p[1]),
                                                       planar ? 0.0 : static_cast<double>(p[2])) * 1e-6;
    }
    // Closest pair by a sweep along x: a pair farther apart in x than the best so far is no closer.
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return x[static_cast<std::size_t>(a)].x() < x[static_cast<std::size_t>(b)].x(); });
    double best = std::numeric_limits<double>::infinity();
    for (int a = 0; a < n; ++a) {
      const Eigen::Vector3d& xa = x[static_cast<std::size_t>(order[static_cast<std::size_t>(a)])];
      for (int b = a + 1; b < n; ++b) {
        const Eigen::Vector3d& xb = x[static_cast<std::size_t>(order[static_cast<std::size_t>(b)])];
        if (xb.x() - xa.x() >= best) break;
        best = std::min(best, (xb - xa).norm());
      }
    }
    m.min_distance.push_back(n > 1 ? static_cast<float>(best) : kNaN);
    double longest = -1.0;
    for (const auto& [i, j] : edges) {
      const std::int64_t* p = &run.position_um[(static_cast<std::size_t>(r) * n + i) * 3];
      const std::int64_t* q = &run.position_um[(static_cast<std::size_t>(r) * n + j) * 3];
      const Eigen::Vector3d d(static_cast<double>(p[0] - q[0]), static_cast<double>(p[1] - q[1]), static_cast<double>(p[2] - q[2]));
      longest = std::max(longest, d.norm() * 1e-6);
    }
    m.longest_link.push_back(longest >= 0.0 ? static_cast<float>(longest) : kNaN);
  }
  return m;
}

std::string replay_html(const RunData& run, const ReplayOptions& options, ReplayReport* report) {
  if (options.plans != "auto" && options.plans != "all" && options.plans != "none")
    throw std::invalid_argument("plans: '" + options.plans + "' is not one of auto, all, none");
  const sim::Scenario& sc = run.scenario;
  const auto& c = sc.controller;
  std::vector<std::uint8_t> blob;
  ordered_json meta;
  meta["format"] = 1;
  meta["name"] = sc.name;
  meta["dir"] = run.dir;
  meta["agents"] = run.agents;
  meta["records"] = run.records();
  meta["dt"] = sc.dt;
  meta["step"] = run.step;
  meta["time"] = run.time;
  meta["safety_distance"] = c.collision.safety_distance;
  meta["max_distance"] = c.connectivity.max_distance;
  meta["plane"] = sc.planar() ? "xy" : "xyz";
  meta["connectivity"] = c.connectivity.constraints != ConstraintMode::kNone;
  meta["velocity_limit"] = std::max(c.velocity_max.maxCoeff(), -c.velocity_min.minCoeff());  // [m/s] largest bound
  meta["dynamics"] = sc.dynamics.model;
  meta["horizon"] = c.prediction_horizon;
  meta["trail_seconds"] = options.trail_seconds;
  ordered_json edges = ordered_json::array();
  for (const auto& [i, j] : undirected_edges(sc)) edges.push_back({i, j});
  meta["edges"] = std::move(edges);
  meta["obstacles"] = ordered_json::array();
  for (const auto& o : sc.obstacles) meta["obstacles"].push_back(obstacle_json(o));
  meta["workspace"] = c.workspace.enabled ? ordered_json{{"min", vec(c.workspace.min)}, {"max", vec(c.workspace.max)}} : ordered_json(nullptr);
  ordered_json controlled = ordered_json::array();
  for (const auto& a : sc.agents) controlled.push_back(a.controlled);
  meta["controlled"] = std::move(controlled);
  if (!run.summary_json.empty()) {
    try {
      meta["summary"] = ordered_json::parse(run.summary_json);
    } catch (const nlohmann::json::exception& e) {
      throw std::invalid_argument(run.dir + "/summary.json: not JSON: " + e.what());
    }
  } else {
    meta["summary"] = nullptr;
  }

  ordered_json blobs;
  blobs["positions"] = append(blob, encode_positions(run));
  blobs["positions"]["encoding"] = "delta2-zigzag-varint-um";
  blobs["status"] = append(blob, encode_status(run));
  blobs["status"]["encoding"] = "rle-u8-varint";
  const RecordMetrics metrics = record_metrics(run);
  blobs["min_distance"] = append(blob, raw_bytes(metrics.min_distance));
  blobs["min_distance"]["encoding"] = "f32";
  blobs["longest_link"] = append(blob, raw_bytes(metrics.longest_link));
  blobs["longest_link"]["encoding"] = "f32";
  if (!run.attitude.empty()) {
    blobs["attitude"] = append(blob, encode_attitude(run));
    blobs["attitude"]["encoding"] = "i16-quaternion-wxyz";
  }
  ReplayReport rep;
  if (options.plans == "none") {
    rep.plans_note = "left out (--plans none)";
  } else if (!run.plans_note.empty()) {
    rep.plans_note = run.plans_note;
  } else if (run.plans.xyz.empty()) {
    rep.plans_note = "no predicted.f32 in the run folder";
  } else {
    std::vector<int> plan_records;
    const auto bytes = encode_plans(run, plan_records);
    const double mb = static_cast<double>(bytes.size()) * 4.0 / 3.0 / 1e6;
    if (options.plans == "auto" && mb > options.plan_budget_mb) {
      char b[160];
      std::snprintf(b, sizeof b, "left out: %.1f MB encoded, more than %.0f MB (--plans all includes them)", mb, options.plan_budget_mb);
      rep.plans_note = b;
    } else {
      blobs["plans"] = append(blob, bytes);
      blobs["plans"]["encoding"] = "step-zigzag-varint-mm";
      blobs["plans"]["horizon"] = run.plans.horizon;
      blobs["plans"]["records"] = plan_records;
      rep.plans_included = true;
    }
  }
  meta["plans_note"] = rep.plans_note;
  meta["blobs"] = std::move(blobs);

  const std::string data = detail::base64(blob);
  std::string script(detail::replay_script());
  for (std::size_t at = 0; (at = script.find("</script", at)) != std::string::npos;) script.replace(at, 2, "<\\/");
  std::string page(detail::replay_template());
  replace_once(page, "<!--FMPC:TITLE-->", html_escape(sc.name.empty() ? std::string("fmpc replay") : sc.name + " - fmpc replay"));
  replace_once(page, "<!--FMPC:META-->", script_json(meta));
  replace_once(page, "<!--FMPC:DATA-->", data);
  replace_once(page, "<!--FMPC:SCRIPT-->", script);
  rep.bytes = page.size();
  rep.data_bytes = data.size();
  if (report) *report = rep;
  return page;
}

ReplayReport write_replay(const std::string& dir, const std::string& out, const ReplayOptions& options) {
  const RunData run = read_run(dir, options);
  ReplayReport rep;
  const std::string page = replay_html(run, options, &rep);
  sim::write_file_atomic(out, page);
  return rep;
}

}  // namespace fmpc::view
