#include <fmpc/net/process.hpp>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cstring>
#include <stdexcept>
#include <utility>

namespace fmpc::net {

namespace {
int pidfd_open(pid_t pid) { return static_cast<int>(syscall(SYS_pidfd_open, pid, 0)); }
constexpr unsigned kCloseRangeCloexec = 1U << 2;  // CLOSE_RANGE_CLOEXEC (linux/close_range.h)
}  // namespace

ChildProcess ChildProcess::spawn(const std::vector<std::string>& argv, bool new_group, const std::string& out_path,
                                 const std::string& err_path) {
  if (argv.empty()) throw std::runtime_error("spawn: empty argv");
  std::vector<char*> cargv;
  for (const auto& a : argv) cargv.push_back(const_cast<char*>(a.c_str()));
  cargv.push_back(nullptr);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    // Child: async-signal-safe calls only until exec.
    if (new_group) setpgid(0, 0);
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);  // the parent died before prctl
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, nullptr);  // the parent may block signals for a sigwait thread
    if (!out_path.empty()) {
      const int fd = open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
      if (fd >= 0) dup2(fd, 1);
    }
    if (!err_path.empty()) {
      const int fd = open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
      if (fd >= 0) dup2(fd, 2);
    }
    // Nothing but stdin, stdout and stderr crosses exec: Cyclone's sockets and every other
    // descriptor of the parent get close-on-exec (close_range, Linux 5.11; else one by one).
    if (syscall(SYS_close_range, 3U, ~0U, kCloseRangeCloexec) != 0)
      for (int fd = 3; fd < 65536; ++fd) fcntl(fd, F_SETFD, FD_CLOEXEC);
    execv(cargv[0], cargv.data());
    _exit(127);
  }
  if (new_group) setpgid(pid, pid);  // also from the parent: no race with signal()
  ChildProcess c;
  c.pid_ = pid;
  c.group_ = new_group;
  c.pidfd_ = pidfd_open(pid);
  if (c.pidfd_ < 0) throw std::runtime_error(std::string("pidfd_open: ") + std::strerror(errno));
  return c;
}

ChildProcess::~ChildProcess() {
  if (running()) stop(0.0);
  close_fd();
}

ChildProcess::ChildProcess(ChildProcess&& o) noexcept
    : pid_(std::exchange(o.pid_, -1)), pidfd_(std::exchange(o.pidfd_, -1)), group_(o.group_), status_(o.status_) {}

ChildProcess& ChildProcess::operator=(ChildProcess&& o) noexcept {
  if (this != &o) {
    if (running()) stop(0.0);
    close_fd();
    pid_ = std::exchange(o.pid_, -1);
    pidfd_ = std::exchange(o.pidfd_, -1);
    group_ = o.group_;
    status_ = o.status_;
  }
  return *this;
}

void ChildProcess::close_fd() {
  if (pidfd_ >= 0) close(pidfd_);
  pidfd_ = -1;
}

std::optional<int> ChildProcess::wait(double timeout_s) {
  if (pid_ <= 0) return std::nullopt;
  if (status_) return status_;
  using clock = std::chrono::steady_clock;
  const auto deadline = clock::now() + std::chrono::duration<double>(timeout_s < 0 ? 1e9 : timeout_s);
  for (;;) {
    int st = 0;
    const pid_t r = waitpid(pid_, &st, WNOHANG);
    if (r == pid_) {
      status_ = st;
      if (group_) kill(-pid_, SIGKILL);  // descendants left in the group go with it
      return status_;
    }
    if (r < 0 && errno != EINTR) return std::nullopt;
    const double left = std::chrono::duration<double>(deadline - clock::now()).count();
    if (left <= 0) return std::nullopt;
    pollfd p{pidfd_, POLLIN, 0};
    poll(&p, 1, static_cast<int>(std::min(left * 1000.0 + 1.0, static_cast<double>(INT_MAX))));
  }
}

void ChildProcess::signal(int sig) const {
  if (pid_ <= 0 || status_) return;
  if (group_) kill(-pid_, sig);
  else kill(pid_, sig);
}

int ChildProcess::stop(double grace_s) {
  if (pid_ <= 0) return -1;
  if (!status_) {
    signal(SIGTERM);
    if (!wait(grace_s)) {
      signal(SIGKILL);
      wait(-1);
    }
  }
  return exit_code();
}

int ChildProcess::exit_code() const {
  if (!status_) return -1;
  if (WIFEXITED(*status_)) return WEXITSTATUS(*status_);
  if (WIFSIGNALED(*status_)) return 128 + WTERMSIG(*status_);
  return -1;
}

std::string self_executable() {
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) throw std::runtime_error("readlink(/proc/self/exe) failed");
  buf[n] = '\0';
  return buf;
}

}  // namespace fmpc::net
