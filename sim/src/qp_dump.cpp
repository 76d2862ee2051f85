#include <fmpc/qp/qp_io.hpp>
#include <fmpc/sim/qp_dump.hpp>

#include <stdexcept>

namespace fmpc::sim {

QpDump::QpDump(const std::string& path) : file_(std::fopen(path.c_str(), "wb")) {
  if (!file_) throw std::runtime_error("cannot write " + path);
  buffer_.reserve(1 << 20);
}

QpDump::~QpDump() {
  flush();
  std::fclose(file_);
}

void QpDump::on_qp(const QpView& qp) {
  std::string line = qp::qp_to_json(qp.H, qp.f, qp.lb, qp.ub, qp.A, qp.b, qp.x, qp.agent, qp.step, qp.status ? qp.status : "");
  std::lock_guard<std::mutex> lock(mutex_);
  buffer_ += line;
  buffer_ += '\n';
  ++count_;
  if (buffer_.size() > (1u << 20)) {
    std::fwrite(buffer_.data(), 1, buffer_.size(), file_);
    buffer_.clear();
  }
}

void QpDump::flush() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!buffer_.empty()) std::fwrite(buffer_.data(), 1, buffer_.size(), file_);
  buffer_.clear();
  std::fflush(file_);
}

}  // namespace fmpc::sim
