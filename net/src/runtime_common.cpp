#include "runtime_common.hpp"

#include "signals.hpp"

#include <sys/resource.h>

#include <cmath>
#include <stdexcept>
#include <string>

namespace fmpc::net {

const char* to_string(TimingMode m) { return m == TimingMode::kLockstep ? "lockstep" : "realtime"; }

TimingMode parse_mode(const std::string& s) {
  if (s == "lockstep") return TimingMode::kLockstep;
  if (s == "realtime") return TimingMode::kRealtime;
  throw std::invalid_argument("--mode: '" + s + "' must be lockstep or realtime");
}

void RuntimeOptions::validate() const {
  dds.validate();
  auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v))
      throw std::invalid_argument(std::string(name) + ": " + std::to_string(v) + " must be positive");
  };
  positive(speed, "--speed");
  if (!(drop >= 0.0 && drop < 1.0)) throw std::invalid_argument("--drop: " + std::to_string(drop) + " must be in [0, 1)");
  if (!(delay >= 0.0 && delay < 60.0)) throw std::invalid_argument("--delay: " + std::to_string(delay * 1e3) + " ms must be in [0, 60000)");
  positive(stale_after, "--stale-after");
  positive(lost_after, "--lost-after");
  if (!(lost_after > stale_after))
    throw std::invalid_argument("--lost-after: " + std::to_string(lost_after) + " must exceed --stale-after (" +
                                std::to_string(stale_after) + ")");
  if (!(lost_inflation >= 0.0)) throw std::invalid_argument("--lost-inflation: must be >= 0");
  positive(cmd_timeout, "--cmd-timeout");
  positive(step_timeout, "--step-timeout");
  positive(start_timeout, "--start-timeout");
  if (neighbour_positions != "mocap" && neighbour_positions != "message")
    throw std::invalid_argument("--neighbour-positions: '" + neighbour_positions + "' must be mocap or message");
  if (duration == 0.0 || std::isnan(duration)) throw std::invalid_argument("--duration: must be positive");
}

Node::Node(const DdsOptions& options) {
  detail::install_stop_handler();
  participant_ = std::make_unique<Participant>(options);
  guard_ = GuardCondition(*participant_);
  detail::set_stop_guard(guard_.get());
  ws_ = WaitSet(*participant_);
  ws_.attach(guard_.get());
}

Node::~Node() { detail::set_stop_guard(0); }

void enable_matched_status(dds_entity_t e, bool writer) {
  dds_set_status_mask(e, writer ? DDS_PUBLICATION_MATCHED_STATUS : DDS_SUBSCRIPTION_MATCHED_STATUS);
}

double process_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

void check_supported(const sim::Scenario& sc) {
  if (sc.second_pass)
    throw std::invalid_argument(sc.source + ": controller.second_pass: true is not supported by the DDS runtime");
}

sim::Scenario with_duration(const sim::Scenario& scenario, const RuntimeOptions& options) {
  sim::Scenario s = scenario;
  if (options.duration > 0) s.duration = options.duration;
  return s;
}

}  // namespace fmpc::net
