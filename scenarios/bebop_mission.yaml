# Issue 14: the three Bebops of Sec. 4.3 (bebop.yaml) with a moving virtual leader instead of the
# hovering anchor: all three controlled, the leader (the formation's reference point: where the
# anchor's slot, displacement 0, should be) starts where the anchor hovered and flies a loop
# inside the workspace at 0.05 m/s. The paper's values as in bebop.yaml (Hp 15, Hu 10, k_d 1,
# gamma 1000, lambda adaptive 20..100 with e_r 3, the 4.75 m x 3 m workspace, no connectivity
# constraints); ours: the leader, its path and speed, D = 0.5, noise 0.01 m, |u| <= 0.3 m/s, and
# the leader gain 10 (with gamma 1000, gain 1 took the reference point to the leader with a time
# constant of about 35 s: 0.19 m RMS behind it on the loop; gain 10: 0.008 m).
name: three Bebops behind a moving virtual leader
seed: 1
dt: 0.1
duration: 150
agents:
  - {position: [-1.8, -1.0, 1.0], displacement: [-1.5, 0.0, 0.0]}
  - {position: [1.5, -0.8, 1.0], displacement: [-0.75, -1.2, 0.0]}
  - {position: [1.5, 0.8, 1.0], displacement: [0.0, 0.0, 0.0]}
graph:
  adjacency:
    - [0, 1, 1]
    - [1, 0, 1]
    - [1, 1, 0]
controller:
  formulation: robust
  architecture: distributed
  prediction_horizon: 15
  control_horizon: 10
  consensus_weight: {min: 20, max: 100, error_threshold: 3}
  control_weight: 1000
  velocity_limit: 0.3
  collision: {constraints: both, safety_distance: 0.5, gain: 1, plane: xy}
  connectivity: {constraints: none}
  workspace: {min: [-2.375, -1.5, 0], max: [2.375, 1.5, 3]}
noise: {position_stddev: 0.01}
success: {formation_tolerance: 0.05}
mission:
  leader: {position: [1.5, 0.8, 1.0], speed: 0.05, informed: all, gain: 10}
  events:
    - {at: 40, waypoints: [[0.5, 0.8, 1.0], [0.5, 1.2, 1.0], [1.5, 1.2, 1.0], [1.5, 0.8, 1.0]]}
