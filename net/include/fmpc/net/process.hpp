// Child processes for `fmpc launch` and the multi-process tests: no orphans, even on failure.
// Each child asks the kernel to SIGKILL it when its parent dies (PR_SET_PDEATHSIG); a child may
// lead its own process group so that killing the group takes its descendants too; the destructor
// kills and reaps a child still running. Waits poll a pidfd with a timeout (no sleeps). A child
// inherits only stdin, stdout and stderr: every other descriptor (Cyclone's sockets among them) is
// made close-on-exec between fork and exec.
#pragma once

#include <sys/types.h>

#include <optional>
#include <string>
#include <vector>

namespace fmpc::net {

class ChildProcess {
 public:
  ChildProcess() = default;
  //! Starts argv[0] (a path) with argv. new_group: the child leads a new process group.
  //! stdout_path / stderr_path: redirect to these files if non-empty. Throws std::runtime_error.
  static ChildProcess spawn(const std::vector<std::string>& argv, bool new_group = false,
                            const std::string& stdout_path = "", const std::string& stderr_path = "");
  ~ChildProcess();
  ChildProcess(ChildProcess&& o) noexcept;
  ChildProcess& operator=(ChildProcess&& o) noexcept;
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  bool running() const { return pid_ > 0 && !status_; }
  //! Waits up to timeout_s [s] (< 0: forever) for the child to exit; returns its wait status.
  std::optional<int> wait(double timeout_s);
  //! Sends sig to the child (to its whole group if it leads one). No effect once reaped.
  void signal(int sig) const;
  //! SIGTERM, wait up to grace_s, then SIGKILL (group), and reap.
  int stop(double grace_s);
  //! Exit code (0..255), 128 + signal if killed, -1 if still running.
  int exit_code() const;

 private:
  void close_fd();
  pid_t pid_ = -1;
  int pidfd_ = -1;
  bool group_ = false;
  std::optional<int> status_;
};

//! Path of the running executable (/proc/self/exe).
std::string self_executable();

}  // namespace fmpc::net
