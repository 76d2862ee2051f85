# Issue 14: four quadcopters in a square formation follow a virtual leader along a 4 m square
# path at 0.5 m/s, every quadcopter informed, connectivity on. Not from the paper (it has no goal):
# the leader, its path and every number here are ours. D = 0.5, E = 3.5 (the formation's diagonal
# is 2.1 m), noise 0.01 m, lambda 10, gamma 1, |u| <= 2 m/s.
name: a leader along a square path
seed: 1
dt: 0.1
duration: 45
agents:
  - {position: [-0.75, -0.75, 1.0], displacement: [-0.75, -0.75, 0.0]}
  - {position: [0.75, -0.75, 1.0], displacement: [0.75, -0.75, 0.0]}
  - {position: [0.75, 0.75, 1.0], displacement: [0.75, 0.75, 0.0]}
  - {position: [-0.75, 0.75, 1.0], displacement: [-0.75, 0.75, 0.0]}
graph: complete
controller:
  formulation: robust
  architecture: distributed
  consensus_weight: 10
  control_weight: 1
  velocity_limit: 2
  collision: {constraints: both, safety_distance: 0.5, gain: 10, plane: xy}
  connectivity: {constraints: both, max_distance: 3.5, gain: 1}
noise: {position_stddev: 0.01}
success: {formation_tolerance: 0.05}
mission:
  leader: {position: [0, 0, 1], speed: 0.5, informed: all, gain: 1}
  events:
    - {at: 2, waypoints: [[4, 0, 1], [4, 4, 1], [0, 4, 1], [0, 0, 1]]}
