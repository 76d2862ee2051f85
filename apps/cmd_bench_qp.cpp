// fmpc bench qp FILE [--reps R] [--json OUT]: solves every QP of a JSON-lines QP file (format in
// qp/include/fmpc/qp/qp_io.hpp) R times with fmpc::qp::Solver, cold (each solve from scratch,
// Cholesky included) and warm (in file order, one solver per agent, warm-started from the
// previous QP of the same agent), and prints the median and p99 solve times [us] and the largest
// KKT residual. --json OUT writes one entry per line of the file, in order.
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

}  // namespace

int cmd_bench_qp(const Args& args) {
  const ArgParser p(args, {"--reps", "--json"}, {});
  if (p.positionals().size() != 1)
    throw std::invalid_argument("usage: fmpc bench qp FILE [--reps R] [--json OUT]");
  const std::string file = p.positionals()[0];
  const long reps = p.integer("--reps", 10);
  if (reps < 1) throw std::invalid_argument("option --reps: " + std::to_string(reps) + " should be >= 1");
  const std::vector<qp::QpRecord> qps = qp::read_qp_file(file);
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
