#include "signals.hpp"

#include <signal.h>

#include <atomic>
#include <thread>

namespace fmpc::net::detail {

namespace {
std::atomic<bool> g_stop{false};
std::atomic<dds_entity_t> g_guard{0};
std::atomic<bool> g_installed{false};
}  // namespace

void install_stop_handler() {
  if (g_installed.exchange(true)) return;
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  std::thread([set] {
    for (;;) {
      int sig = 0;
      if (sigwait(&set, &sig) != 0) continue;
      g_stop = true;
      if (const dds_entity_t g = g_guard.load(); g > 0) dds_set_guardcondition(g, true);
    }
  }).detach();
}

void set_stop_guard(dds_entity_t guard) {
  g_guard = guard;
  if (g_stop && guard > 0) dds_set_guardcondition(guard, true);
}

bool stop_requested() { return g_stop.load(); }

}  // namespace fmpc::net::detail
