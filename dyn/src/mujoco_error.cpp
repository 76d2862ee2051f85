#include "fmpc/dyn/mujoco_error.hpp"

#include <mujoco/mujoco.h>

#include <atomic>
#include <cstring>
#include <mutex>
#include <string>

namespace fmpc::dyn {
namespace {

std::atomic<long> g_warnings{0};
std::mutex g_warning_mutex;
char g_last_warning[512] = {0};

// Called by MuJoCo instead of its print-and-exit handler. MuJoCo's C code is built with unwind
// tables (x86-64 default), so the exception crosses it; the mjData it was working on is then
// in an undefined state and must be reset or discarded (RigidBodySwarm reports kPhysicsError).
void throwing_error(const char* message) { throw MujocoError(std::string("MuJoCo error: ") + message); }

void counting_warning(const char* message) {
  g_warnings.fetch_add(1, std::memory_order_relaxed);
  std::lock_guard<std::mutex> lock(g_warning_mutex);
  std::strncpy(g_last_warning, message, sizeof(g_last_warning) - 1);
}

}  // namespace

void install_error_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_error = throwing_error;
    mju_user_warning = counting_warning;
  });
}

long warning_count() { return g_warnings.load(std::memory_order_relaxed); }

std::string last_warning() {
  std::lock_guard<std::mutex> lock(g_warning_mutex);
  return g_last_warning;
}

}  // namespace fmpc::dyn
