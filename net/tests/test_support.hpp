// Test helpers: a DDS domain and partition unique to this test process, so that tests running in
// parallel (here or in another worktree on the same host) never see each other's samples.
#pragma once

#include <fmpc/net/config.hpp>

#include <unistd.h>

#include <chrono>
#include <functional>
#include <string>

namespace fmpc::net::test {

inline DdsOptions unique_options(const std::string& name) {
  DdsOptions o;
  const auto salt = static_cast<unsigned long>(std::chrono::steady_clock::now().time_since_epoch().count());
  o.domain = 1 + static_cast<int>((static_cast<unsigned long>(getpid()) * 31 + std::hash<std::string>{}(name)) % 200);
  o.partition = "fmpc-test-" + name + "-" + std::to_string(getpid()) + "-" + std::to_string(salt % 1000000007UL);
  return o;
}

}  // namespace fmpc::net::test
