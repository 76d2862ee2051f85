# The Gazebo experiment (Sec. 4.2, Fig. 7-10; scenarios/gazebo_column.yaml) at the paper's 5 m/s,
# flown by MuJoCo rigid bodies (docs/dynamics.md, "Kinematic versus rigid body"). Two keys the
# kinematic file does not need:
# - controller.acceleration_limit: 2 m/s^2 per axis (issue 5 input-rate rows). The tilt cap
#   (35 deg) bounds the horizontal acceleration by (g + a_z) tan(35 deg); with every axis at the
#   per-axis limit a (horizontal sqrt(2) a, vertical -a) that allows a <= g tan / (sqrt(2) + tan)
#   = 3.25 m/s^2; 2 leaves about 40 % for the velocity loop's feedback, drag (1.2 m/s^2 at
#   5 m/s) and the attitude transients (2.5 already lets the clearance shrink to 0.51 m).
# - dynamics.command_ramp_time: 0.1 s (= dt): each command reaches the vehicle as a ramp from the
#   previous one with its slope as acceleration feed-forward, so the vehicle's velocity follows
#   the rate-limited commands instead of lagging them by the velocity loop's 0.2 s.
# Feed: velocity (the Bebops); `dynamics.feed: position` (RotorS) meets the same bounds (tested).
name: four rigid-body quadcopters around a column
seed: 1
dt: 0.1
duration: 20
agents:
  - {position: [-0.5, -0.5, 1.0], displacement: [1.5, 1.5, 1.5]}
  - {position: [1.5, -0.5, 1.5], displacement: [-0.5, 1.5, 1.0]}
  - {position: [1.5, 1.5, 1.0], displacement: [-0.5, -0.5, 1.5]}
  - {position: [-0.5, 1.5, 1.5], displacement: [1.5, -0.5, 1.0]}
graph: complete
obstacles:
  - {type: cylinder, center: [0.5, 0.5], radius: 0.1}
controller:
  formulation: robust
  architecture: distributed
  reference: dynamic
  prediction_horizon: 15
  control_horizon: 10
  consensus_weight: 10
  control_weight: 1
  velocity_limit: 5
  acceleration_limit: 2
  collision: {constraints: both, safety_distance: 0.5, gain: 10, plane: xy, sensing_radius: 5}
  connectivity: {constraints: both, max_distance: 3.5, gain: 1}
noise: {position_stddev: 0.01}
success: {formation_tolerance: 0.05}
dynamics: {model: mujoco, feed: velocity, command_ramp_time: 0.1}
