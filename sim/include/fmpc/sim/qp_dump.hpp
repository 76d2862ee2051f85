// `fmpc run --dump-qp FILE`: every QP the controllers form, one JSON object per line in the
// exchange format of qp/include/fmpc/qp/qp_io.hpp (issue 4, section 2). Not for the control loop:
// formatting a line allocates; the file is written in large buffered blocks.
#pragma once

#include <fmpc/mpc/controller.hpp>

#include <cstdio>
#include <mutex>
#include <string>

namespace fmpc::sim {

class QpDump final : public QpSink {
 public:
  //! Creates (truncates) `path`. Throws std::runtime_error if it cannot.
  explicit QpDump(const std::string& path);
  ~QpDump() override;
  QpDump(const QpDump&) = delete;
  QpDump& operator=(const QpDump&) = delete;

  //! Thread-safe; with several simulator threads the lines of one step come in any order.
  void on_qp(const QpView& qp) override;
  void flush();
  long count() const { return count_; }

 private:
  std::FILE* file_ = nullptr;
  std::string buffer_;
  std::mutex mutex_;
  long count_ = 0;
};

}  // namespace fmpc::sim
