// predicted.f32: every recorded step's predicted positions x_i(k+1..k+Hp | k) of every quadcopter,
// the plans the viewer draws (fmpc view). Written by `fmpc run` while it flies, one step at a
// time, so a long run of a large swarm never holds its plans in memory.
//
// File layout (little-endian):
//   header, 32 bytes: char magic[8] = "FMPCPRD1"; int32 agents n; int32 horizon Hp;
//                     int32 records (filled in when the file is closed); float32 dt [s];
//                     int32 reserved[2] = 0
//   per record:       int32 step k; float32 xyz[n][Hp][3] [m]  (x_i(k+s+1 | k), s = 0..Hp-1)
// An uncontrolled quadcopter's prediction is its position held; a controller that returned
// fewer than Hp predictions has its last one repeated.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <cstdio>
#include <span>
#include <string>
#include <vector>

namespace fmpc::sim {

struct Trajectory;

//! Receives each controller's predicted positions as it computes (SimulatorOptions::plan_sink).
//! Called from the simulator's worker threads, each quadcopter by one thread at a time.
class PlanSink {
 public:
  virtual ~PlanSink() = default;
  //! predicted: x_i(k+1..k+Hp | k) [m], valid during the call only.
  virtual void on_predicted(int agent, int step, std::span<const Eigen::Vector3d> predicted) = 0;
};

//! Writes predicted.f32 through a temporary name: `path + ".tmp"` while flying, renamed by
//! finish(); removed if the writer is destroyed before finish() (a run that failed).
class PredictedWriter final : public PlanSink {
 public:
  //! n quadcopters, horizon Hp, control period dt [s]. Opens nothing yet (the run may still fail
  //! its setup): the file is created by the first record().
  PredictedWriter(std::string path, int agents, int horizon, double dt);
  ~PredictedWriter() override;
  PredictedWriter(const PredictedWriter&) = delete;
  PredictedWriter& operator=(const PredictedWriter&) = delete;

  void on_predicted(int agent, int step, std::span<const Eigen::Vector3d> predicted) override;
  //! For who has a plan and not the predictions (the DDS world): the plan U (Hu velocities
  //! [m/s], the last held) integrated from x0 as the controller predicts, Eq. A.3:
  //! x(k+t+1|k) = x0 + T sum_{s<=t} u_min(s, Hu-1). `velocity(s)` gives u_s for s < length.
  template <class Velocity>
  void on_plan(int agent, int step, const Eigen::Vector3d& x0, int length, Velocity velocity) {
    if (agent < 0 || agent >= n_ || length <= 0) return;
    Eigen::Vector3d x = x0;
    float* out = buffer_.data() + static_cast<size_t>(agent) * hp_ * 3;
    for (int t = 0; t < hp_; ++t) {
      x += period_ * Eigen::Vector3d(velocity(t < length ? t : length - 1));
      for (int a = 0; a < 3; ++a) out[3 * t + a] = static_cast<float>(x[a]);
    }
    step_of_[static_cast<size_t>(agent)] = step;
  }
  //! After Simulator::step(): writes the plans of the trajectory's last record if it is a new one
  //! (so --log-every is followed). Throws std::runtime_error when the file cannot be written.
  void record(const Trajectory& trajectory);
  //! Fills in the record count, closes and renames the file.
  void finish();
  int records() const { return records_; }

 private:
  std::string path_;
  int n_, hp_;
  float dt_;      //!< T [s] (the header's)
  double period_;  //!< T [s]
  std::vector<float> buffer_;  //!< (n x Hp x 3) [m], the last step's plans
  std::vector<int> step_of_;   //!< (n) step whose plan buffer_ holds for quadcopter i (-1 none)
  int last_step_ = -1;         //!< last step written
  int records_ = 0;
  std::FILE* file_ = nullptr;
};

//! predicted.f32 read back (fmpc view, tests). Throws std::runtime_error naming the file.
struct PredictedPlans {
  int agents = 0, horizon = 0;
  double dt = 0.0;                  //!< [s]
  std::vector<int> step;            //!< (records)
  std::vector<float> xyz;           //!< (records x n x Hp x 3) [m]
  int records() const { return static_cast<int>(step.size()); }
};
//! header_only: agents, horizon, dt and the record count (in `step`'s size, values 0) without the
//! plans themselves.
PredictedPlans read_predicted(const std::string& path, bool header_only = false);

}  // namespace fmpc::sim
