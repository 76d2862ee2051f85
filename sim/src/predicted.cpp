// predicted.f32 (sim/include/fmpc/sim/predicted.hpp): the viewer's predicted plans.
#include <fmpc/sim/predicted.hpp>
#include <fmpc/sim/trajectory.hpp>

#include <algorithm>
#include <bit>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace fmpc::sim {

static_assert(std::endian::native == std::endian::little, "predicted.f32 is written in the host's byte order");

namespace {

constexpr char kMagic[8] = {'F', 'M', 'P', 'C', 'P', 'R', 'D', '1'};
constexpr long kHeaderBytes = 32;
constexpr long kRecordsOffset = 16;  //!< byte offset of the record count in the header

struct Header {
  char magic[8];
  std::int32_t agents, horizon, records;
  float dt;
  std::int32_t reserved[2];
};
static_assert(sizeof(Header) == kHeaderBytes);

}  // namespace

PredictedWriter::PredictedWriter(std::string path, int agents, int horizon, double dt)
    : path_(std::move(path)), n_(agents), hp_(std::max(1, horizon)), dt_(static_cast<float>(dt)), period_(dt),
      buffer_(static_cast<size_t>(n_) * hp_ * 3, 0.0f), step_of_(static_cast<size_t>(n_), -1) {}

PredictedWriter::~PredictedWriter() {
  if (!file_) return;
  std::fclose(file_);
  std::error_code ec;
  std::filesystem::remove(path_ + ".tmp", ec);  // the run did not finish: no half-written plans
}

void PredictedWriter::on_predicted(int agent, int step, std::span<const Eigen::Vector3d> predicted) {
  if (agent < 0 || agent >= n_ || predicted.empty()) return;
  float* out = buffer_.data() + static_cast<size_t>(agent) * hp_ * 3;
  for (int s = 0; s < hp_; ++s) {
    const Eigen::Vector3d& p = predicted[std::min(static_cast<size_t>(s), predicted.size() - 1)];
    for (int a = 0; a < 3; ++a) out[3 * s + a] = static_cast<float>(p[a]);
  }
  step_of_[static_cast<size_t>(agent)] = step;
}

void PredictedWriter::record(const Trajectory& tr) {
  if (tr.records() == 0 || tr.step.back() == last_step_) return;
  const int r = tr.records() - 1;
  const int k = tr.step.back();
  if (!file_) {
    if (const auto dir = std::filesystem::path(path_).parent_path(); !dir.empty()) std::filesystem::create_directories(dir);
    file_ = std::fopen((path_ + ".tmp").c_str(), "wb");
    if (!file_) throw std::runtime_error("cannot write " + path_ + ".tmp");
    Header h{};
    std::memcpy(h.magic, kMagic, sizeof kMagic);
    h.agents = n_;
    h.horizon = hp_;
    h.dt = dt_;
    if (std::fwrite(&h, sizeof h, 1, file_) != 1) throw std::runtime_error("cannot write " + path_ + ".tmp");
  }
  // Quadcopters without a plan at this step (uncontrolled) hold their position.
  for (int i = 0; i < n_ && i < tr.agents; ++i) {
    if (step_of_[static_cast<size_t>(i)] == k) continue;
    float* out = buffer_.data() + static_cast<size_t>(i) * hp_ * 3;
    for (int s = 0; s < hp_; ++s)
      for (int a = 0; a < 3; ++a) out[3 * s + a] = static_cast<float>(tr.x(r, i)[a]);
  }
  const std::int32_t step = k;
  if (std::fwrite(&step, sizeof step, 1, file_) != 1 ||
      std::fwrite(buffer_.data(), sizeof(float), buffer_.size(), file_) != buffer_.size())
    throw std::runtime_error("cannot write " + path_ + ".tmp");
  last_step_ = k;
  ++records_;
}

void PredictedWriter::finish() {
  if (!file_) return;
  const std::int32_t records = records_;
  const bool ok = std::fseek(file_, kRecordsOffset, SEEK_SET) == 0 && std::fwrite(&records, sizeof records, 1, file_) == 1;
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!ok || !closed) throw std::runtime_error("cannot write " + path_ + ".tmp");
  std::filesystem::rename(path_ + ".tmp", path_);
}

PredictedPlans read_predicted(const std::string& path, bool header_only) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot read");
  Header h{};
  f.read(reinterpret_cast<char*>(&h), sizeof h);
  if (!f || std::memcmp(h.magic, kMagic, sizeof kMagic) != 0) throw std::runtime_error(path + ": not a predicted.f32 file (magic FMPCPRD1)");
  if (h.agents < 0 || h.horizon < 1 || h.records < 0) throw std::runtime_error(path + ": bad header");
  const auto size = std::filesystem::file_size(path);
  const auto per_record = 4 + static_cast<std::uintmax_t>(h.agents) * h.horizon * 3 * 4;
  if (size != kHeaderBytes + per_record * static_cast<std::uintmax_t>(h.records))
    throw std::runtime_error(path + ": " + std::to_string(size) + " bytes, header says " + std::to_string(h.records) +
                             " records of " + std::to_string(per_record));
  PredictedPlans p;
  p.agents = h.agents;
  p.horizon = h.horizon;
  p.dt = h.dt;
  p.step.resize(static_cast<size_t>(h.records));
  if (header_only) return p;
  p.xyz.resize(static_cast<size_t>(h.records) * h.agents * h.horizon * 3);
  const size_t block = static_cast<size_t>(h.agents) * h.horizon * 3;
  for (int r = 0; r < h.records; ++r) {
    f.read(reinterpret_cast<char*>(&p.step[static_cast<size_t>(r)]), 4);
    f.read(reinterpret_cast<char*>(p.xyz.data() + r * block), static_cast<std::streamsize>(block * 4));
  }
  if (!f) throw std::runtime_error(path + ": truncated");
  return p;
}

}  // namespace fmpc::sim
