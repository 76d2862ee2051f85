# Sec. 4.3.1 (the video with five quadcopters): five quadcopters start aligned and take a regular
# pentagon formation in a larger workspace.
# Not given by the paper, chosen here: everything numeric. Spacing 1 m on a line, pentagon of
# radius 1.5 m, complete graph, D = 0.5, E = 5, noise 0.01 m, lambda 10, gamma 1, velocity 1 m/s.
name: five quadcopters from a line to a pentagon
seed: 1
dt: 0.1
duration: 60
agents:
  - {position: [-2, 0, 1], displacement: [0, 1.5, 0]}
  - {position: [-1, 0, 1], displacement: [1.426585, 0.463525, 0]}
  - {position: [0, 0, 1], displacement: [0.881678, -1.213525, 0]}
  - {position: [1, 0, 1], displacement: [-0.881678, -1.213525, 0]}
  - {position: [2, 0, 1], displacement: [-1.426585, 0.463525, 0]}
graph: complete
controller:
  formulation: robust
  architecture: distributed
  consensus_weight: 10
  control_weight: 1
  velocity_limit: 1
  collision: {constraints: both, safety_distance: 0.5, gain: 10, plane: xy}
  connectivity: {constraints: both, max_distance: 5}
  workspace: {min: [-4, -4, 0], max: [4, 4, 3]}
noise: {position_stddev: 0.01}
success: {formation_tolerance: 0.05}
