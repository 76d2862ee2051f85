// MuJoCo's default error handler prints and exits the process. install_error_handlers() (called
// by every fmpc::dyn constructor, idempotent) replaces it with one that throws MujocoError, and
// the warning handler with one that counts and keeps the last warning. Setup code lets
// MujocoError propagate; the control loop catches it and returns a status (it never throws).
#pragma once

#include <stdexcept>
#include <string>

namespace fmpc::dyn {

class MujocoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

//! Installs the throwing error handler and the counting warning handler (process-wide).
void install_error_handlers();

//! Number of MuJoCo warnings seen by this process, and the text of the last one.
long warning_count();
std::string last_warning();

}  // namespace fmpc::dyn
