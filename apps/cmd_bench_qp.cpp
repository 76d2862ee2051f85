// fmpc bench qp FILE [--reps R] [--json OUT] [--compare OTHER.json]: solves every QP of a JSON-lines
// QP file (format in qp/include/fmpc/qp/qp_io.hpp) R times with fmpc::qp::Solver, cold (each solve
// from scratch, Cholesky included) and warm (in file order, one solver per agent, warm-started
// from the previous QP of the same agent), and prints the median and p99 solve times [us] and the
// largest KKT residual. --json OUT writes one entry per line of the file, in order. --compare
// reads another solver's results on the same file (the same JSON layout, written by whatever runs
// that solver; docs/qp.md) and prints the time ratios and how many QPs each solved (compare()).
#include "args.hpp"
#include "commands.hpp"

#include <fmpc/qp/kkt.hpp>
#include <fmpc/qp/qp_io.hpp>
#include <fmpc/qp/solver.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <stdexcept>

namespace fmpc::app {
namespace {

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = p * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

double finite_or_zero(double v) { return std::isfinite(v) ? v : 0.0; }

//! Another solver's result on one QP, as read from its JSON (see compare()).
struct OtherResult {
  std::string status;
  Eigen::VectorXd x;  //!< empty: none given
  double cold_us = -1.0, warm_us = -1.0;  //!< < 0: not measured
};

//! Reads {"problems": [{"status", "x", "cold_us", "warm_us"}, ...]} with one entry per QP of the
//! file, in order (further keys ignored; "x", "cold_us", "warm_us" may be null or absent).
std::vector<OtherResult> read_other(const std::string& path, const std::vector<qp::QpRecord>& qps) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("option --compare: cannot read '" + path + "'");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(path + ": not JSON (" + e.what() + ")");
  }
  if (!j.is_object() || !j.contains("problems") || !j["problems"].is_array())
    throw std::invalid_argument(path + ": key 'problems': expected an array");
  const auto& pr = j["problems"];
  if (pr.size() != qps.size())
    throw std::invalid_argument(path + ": key 'problems': " + std::to_string(pr.size()) + " entries, the QP file has " +
                                std::to_string(qps.size()));
  std::vector<OtherResult> out(qps.size());
  for (size_t i = 0; i < qps.size(); ++i) {
    const auto& e = pr[i];
    const std::string where = path + ": problems[" + std::to_string(i) + "]";
    if (!e.is_object() || !e.contains("status") || !e["status"].is_string())
      throw std::invalid_argument(where + ": key 'status': expected a string");
    out[i].status = e["status"].get<std::string>();
    if (e.contains("x") && !e["x"].is_null()) {
      const auto& x = e["x"];
      if (!x.is_array() || static_cast<int>(x.size()) != qps[i].n())
        throw std::invalid_argument(where + ": key 'x': expected " + std::to_string(qps[i].n()) + " numbers");
      out[i].x.resize(qps[i].n());
      for (int k = 0; k < qps[i].n(); ++k) {
        if (!x[static_cast<size_t>(k)].is_number())
          throw std::invalid_argument(where + ": key 'x': entry " + std::to_string(k) + " is not a number");
        out[i].x(k) = x[static_cast<size_t>(k)].get<double>();
      }
    }
    for (const auto& [key, field] : {std::pair{"cold_us", &OtherResult::cold_us}, std::pair{"warm_us", &OtherResult::warm_us}}) {
      if (!e.contains(key) || e[key].is_null()) continue;
      if (!e[key].is_number() || !(e[key].get<double>() >= 0.0))
        throw std::invalid_argument(where + ": key '" + key + "': expected a time >= 0 [us]");
      out[i].*field = e[key].get<double>();
    }
  }
  return out;
}

//! Our results on one QP, as compare() needs them.
struct OurResult {
  qp::Status status;
  double objective, kkt, cold_us, warm_us;
  int active;  //!< size of the active set at the optimum
};

//! The comparison table's row (issue 20): ours / other of the median per-QP times, cold and warm,
//! over all QPs and over the constrained ones (our optimum has an active constraint); the largest
//! per-QP ratio; and the QPs each solved at 1e-9. Ours solved a QP: optimal with a KKT residual
//! <= 1e-9, or infeasible. The other solved it: it says optimal, its x violates no row or bound by
//! more than 1e-9 (relative, as kkt_residual's primal part) and its objective is within 1e-9
//! (relative to 1 + |ours|) of our certified optimum; or both say infeasible. A "wrong optimal":
//! the other says optimal, but misses by more than 1e-6, or we found the QP infeasible.
void compare(const std::vector<qp::QpRecord>& qps, const std::vector<OurResult>& ours,
             const std::vector<OtherResult>& other, const std::string& name) {
  constexpr double kSolved = 1e-9, kWrong = 1e-6;
  int ours_solved = 0, other_solved = 0, wrong = 0, unchecked = 0;
  for (size_t i = 0; i < qps.size(); ++i) {
    const qp::QpRecord& q = qps[i];
    const bool ours_ok = (ours[i].status == qp::Status::kOptimal && ours[i].kkt <= kSolved) ||
                         ours[i].status == qp::Status::kInfeasible;
    ours_solved += ours_ok;
    if (other[i].status == "infeasible") {
      other_solved += ours[i].status == qp::Status::kInfeasible;
      continue;
    }
    if (other[i].status != "optimal") continue;
    if (ours[i].status == qp::Status::kInfeasible) {
      ++wrong;
      continue;
    }
    if (other[i].x.size() == 0 || ours[i].status != qp::Status::kOptimal) {
      ++unchecked;
      continue;
    }
    const Eigen::VectorXd& x = other[i].x;
    const Eigen::VectorXd zn = Eigen::VectorXd::Zero(q.n()), zm = Eigen::VectorXd::Zero(q.m());
    const double primal = qp::kkt_residual(q.H, q.f, q.lb, q.ub, q.A, q.b, x, zn, zm).primal;
    const double obj = 0.5 * x.dot(q.H * x) + q.f.dot(x);
    const double gap = (obj - ours[i].objective) / (1.0 + std::abs(ours[i].objective));
    if (!std::isfinite(obj) || !(primal <= kWrong) || !(gap <= kWrong)) ++wrong;
    else if (primal <= kSolved && gap <= kSolved) ++other_solved;
  }
  std::printf("compared with %s (%zu QPs):\n", name.c_str(), qps.size());
  for (const bool constrained : {false, true}) {
    std::vector<double> oc, ow, tc, tw;
    for (size_t i = 0; i < qps.size(); ++i) {
      if (constrained && ours[i].active == 0) continue;
      if (other[i].cold_us >= 0.0) {
        oc.push_back(ours[i].cold_us);
        tc.push_back(other[i].cold_us);
      }
      if (other[i].warm_us >= 0.0) {
        ow.push_back(ours[i].warm_us);
        tw.push_back(other[i].warm_us);
      }
    }
    const auto ratio = [](const std::vector<double>& a, const std::vector<double>& b) {
      const double mb = percentile(b, 0.5);
      return mb > 0.0 ? percentile(a, 0.5) / mb : 0.0;
    };
    std::printf("  %-12s cold: ours/other %.2f (medians %.2f / %.2f us, %zu QPs)  warm: %.2f (%.2f / %.2f us, %zu QPs)\n",
                constrained ? "constrained" : "all", ratio(oc, tc), percentile(oc, 0.5), percentile(tc, 0.5), oc.size(),
                ratio(ow, tw), percentile(ow, 0.5), percentile(tw, 0.5), ow.size());
  }
  for (const bool warm : {false, true}) {
    double worst = 0.0;
    size_t at = 0;
    for (size_t i = 0; i < qps.size(); ++i) {
      const double t = warm ? other[i].warm_us : other[i].cold_us;
      if (!(t > 0.0)) continue;
      const double r = (warm ? ours[i].warm_us : ours[i].cold_us) / t;
      if (r > worst) {
        worst = r;
        at = i;
      }
    }
    if (worst > 0.0)
      std::printf("  largest per-QP ratio ours/other, %s: %.2f (%s)\n", warm ? "warm" : "cold", worst,
                  qps[at].name ? qps[at].name->c_str() : ("line " + std::to_string(at + 1)).c_str());
  }
  std::printf("  solved at 1e-9: ours %d/%zu, other %d/%zu; other \"optimal\" but wrong (beyond 1e-6): %d", ours_solved,
              qps.size(), other_solved, qps.size(), wrong);
  if (unchecked > 0) std::printf("; %d \"optimal\" without x (not checked)", unchecked);
  std::printf("\n");
}

}  // namespace

int cmd_bench_qp(const Args& args) {
  const ArgParser p(args, {"--reps", "--json", "--compare"}, {});
  if (p.positionals().size() != 1)
    throw std::invalid_argument("usage: fmpc bench qp FILE [--reps R] [--json OUT] [--compare OTHER.json]");
  const std::string file = p.positionals()[0];
  const long reps = p.integer("--reps", 10);
  if (reps < 1) throw std::invalid_argument("option --reps: " + std::to_string(reps) + " should be >= 1");
  const std::vector<qp::QpRecord> qps = qp::read_qp_file(file);
  const auto compare_with = p.value("--compare");
  std::vector<OtherResult> other;
  if (compare_with) other = read_other(*compare_with, qps);
  const auto json_out = p.value("--json");
  std::ofstream json_file;
  if (json_out) {
    json_file.open(*json_out);
    if (!json_file) throw std::invalid_argument("option --json: cannot write '" + *json_out + "'");
  }
  int max_n = 1, max_m = 0;
  for (const auto& q : qps) {
    max_n = std::max(max_n, q.n());
    max_m = std::max(max_m, q.m());
  }
  using Clock = std::chrono::steady_clock;
  const size_t count = qps.size();
  std::vector<std::vector<double>> cold(count), warm(count);
  std::vector<qp::Status> status(count, qp::Status::kInvalidInput);
  std::vector<double> objective(count, 0.0);
  std::vector<qp::KktResidual> kkt(count);
  std::vector<Eigen::VectorXd> xs(count);
  std::vector<int> active(count, 0);

  // Cold: one solver, no warm start; the result of the first repetition is the one reported.
  qp::Solver solver(max_n, max_m);
  for (const qp::QpRecord& q : qps) solver.solve(q.H, q.f, q.lb, q.ub, q.A, q.b);  // untimed warm-up pass
  for (long r = 0; r < reps; ++r) {
    for (size_t i = 0; i < count; ++i) {
      const qp::QpRecord& q = qps[i];
      const auto t0 = Clock::now();
      const qp::Status st = solver.solve(q.H, q.f, q.lb, q.ub, q.A, q.b, false);
      const auto t1 = Clock::now();
      cold[i].push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
      if (r == 0) {
        status[i] = st;
        objective[i] = solver.objective();
        xs[i] = solver.x();
        active[i] = solver.active_count();
        if (st == qp::Status::kOptimal) kkt[i] = qp::kkt_residual(q.H, q.f, q.lb, q.ub, q.A, q.b, solver);
      }
    }
  }
  // Warm: in file order, one solver per agent (QPs without an agent form one group).
  std::map<long, qp::Solver> per_agent;
  int warm_mismatch = 0;
  for (long r = 0; r < reps; ++r) {
    per_agent.clear();
    for (size_t i = 0; i < count; ++i) {
      const qp::QpRecord& q = qps[i];
      const long agent = q.agent.value_or(-1);
      auto it = per_agent.find(agent);
      if (it == per_agent.end()) it = per_agent.emplace(agent, qp::Solver(max_n, max_m)).first;
      const auto t0 = Clock::now();
      const qp::Status st = it->second.solve(q.H, q.f, q.lb, q.ub, q.A, q.b, true);
      const auto t1 = Clock::now();
      warm[i].push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
      if (r == 0 && (st != status[i] || (st == qp::Status::kOptimal &&
                                         std::abs(it->second.objective() - objective[i]) >
                                             1e-6 * (1.0 + std::abs(objective[i])))))
        ++warm_mismatch;
    }
  }

  std::vector<double> all_cold, all_warm;
  std::map<std::string, int> by_status;
  double worst_gap = 0.0;
  size_t worst_kkt = 0;  // the QP with the largest KKT residual
  int with_reference = 0;
  for (size_t i = 0; i < count; ++i) {
    all_cold.insert(all_cold.end(), cold[i].begin(), cold[i].end());
    all_warm.insert(all_warm.end(), warm[i].begin(), warm[i].end());
    ++by_status[qp::to_string(status[i])];
    if (kkt[i].max() > kkt[worst_kkt].max()) worst_kkt = i;
    const qp::QpRecord& q = qps[i];
    if (q.x && status[i] == qp::Status::kOptimal && q.x->size() == q.n()) {
      const double ref = 0.5 * q.x->dot(q.H * *q.x) + q.f.dot(*q.x);
      worst_gap = std::max(worst_gap, std::abs(objective[i] - ref) / (1.0 + std::abs(ref)));
      ++with_reference;
    }
  }
  std::printf("%s: %zu QPs (n <= %d, m <= %d), %ld repetitions\n", file.c_str(), count, max_n, max_m, reps);
  std::printf("status:");
  for (const auto& [name, c] : by_status) std::printf(" %s %d", name.c_str(), c);
  std::printf("\n");
  std::printf("cold solve [us]: median %.2f  p99 %.2f\n", percentile(all_cold, 0.5), percentile(all_cold, 0.99));
  std::printf("warm solve [us]: median %.2f  p99 %.2f\n", percentile(all_warm, 0.5), percentile(all_warm, 0.99));
  if (count > 0) {
    const qp::KktResidual& k = kkt[worst_kkt];
    const std::string label = qps[worst_kkt].name ? *qps[worst_kkt].name : "line " + std::to_string(worst_kkt + 1);
    std::printf("largest KKT residual (optimal QPs): %.3g (%s: stationarity %.3g, primal %.3g, dual %.3g, "
                "complementarity %.3g)\n",
                k.max(), label.c_str(), k.stationarity, k.primal, k.dual, k.complementarity);
  }
  if (with_reference > 0)
    std::printf("largest relative objective gap to the file's x (%d QPs): %.3g\n", with_reference, worst_gap);
  if (warm_mismatch > 0) std::printf("warning: %d QPs differ between warm and cold solves\n", warm_mismatch);
  if (compare_with) {
    std::vector<OurResult> ours(count);
    for (size_t i = 0; i < count; ++i)
      ours[i] = {status[i], objective[i], kkt[i].max(), percentile(cold[i], 0.5), percentile(warm[i], 0.5), active[i]};
    compare(qps, ours, other, *compare_with);
  }

  if (json_out) {
    json_file << "{\"problems\": [\n";
    for (size_t i = 0; i < count; ++i) {
      nlohmann::ordered_json e;
      e["index"] = i;
      e["name"] = qps[i].name ? nlohmann::ordered_json(*qps[i].name) : nlohmann::ordered_json(nullptr);
      e["status"] = qp::to_string(status[i]);
      e["objective"] = finite_or_zero(objective[i]);
      std::vector<double> x(xs[i].data(), xs[i].data() + xs[i].size());
      e["x"] = x;
      e["active"] = active[i];
      e["kkt"] = kkt[i].max();
      e["kkt_parts"] = {{"stationarity", kkt[i].stationarity}, {"primal", kkt[i].primal}, {"dual", kkt[i].dual},
                        {"complementarity", kkt[i].complementarity}};
      e["cold_us"] = percentile(cold[i], 0.5);
      e["warm_us"] = percentile(warm[i], 0.5);
      json_file << e.dump() << (i + 1 < count ? ",\n" : "\n");
    }
    json_file << "]}\n";
    if (!json_file) {
      std::fprintf(stderr, "fmpc bench qp: writing %s failed\n", json_out->c_str());
      return 1;
    }
  }
  return 0;
}

}  // namespace fmpc::app
