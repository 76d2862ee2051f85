// Safety checked from a recorded trajectory, not from the controllers' own view (issue 13): the
// smallest distance between any two quadcopters over the whole flight, between the recorded
// steps as well as at them. A kinematic quadcopter (Eq. 6) moves on a straight segment at
// constant velocity between two steps, so the distance of a pair over one period is
// |d0 + s (d1 - d0)|, s in [0, 1], whose minimum has a closed form: the check is exact for the
// kinematic plant (it bounds from below what 10 or any number of interpolated points would see)
// and the straight-line interpolation of the recorded positions for a rigid body.
#pragma once

#include <fmpc/sim/trajectory.hpp>

#include <optional>

namespace fmpc::sim {

struct ContinuousSafety {
  std::optional<double> min_distance;  //!< [m] over every pair and every instant; none with one quadcopter
  int min_record = -1;                 //!< the period [record, record + 1] where it occurs
  int pair_i = -1, pair_j = -1;        //!< the pair
  int unsafe_periods = 0;              //!< periods in which some pair comes closer than `limit`
};

//! Minimum over pairs (i < j) and s in [0, 1] of the distance |mask (x_i - x_j)| between
//! consecutive records r and r + 1, positions linear in s; planar = x-y only (the collision
//! plane). `limit` (e.g. D) counts the periods that go below it. O(records x (n log n + close pairs)):
//! pairs are pruned by a sweep along x with the largest displacement of the period.
ContinuousSafety continuous_safety(const Trajectory& trajectory, bool planar, double limit);

//! The closed form above for one pair and one period: min over s in [0, 1] of |a0 + s (a1 - a0)|.
double segment_min_distance(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1);

}  // namespace fmpc::sim
