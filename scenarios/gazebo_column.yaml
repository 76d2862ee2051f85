# Sec. 4.2, Fig. 7-10: four quadcopters in 3-D around a column at (0.5, 0.5), complete graph,
# connectivity maintenance on, T = 0.1 s, k_d = 10, velocity limits [-5, 5], Hp = 15, Hu = 10.
# The four start on the corners of a 2 m square centred on the column, at two heights, and take
# the opposite corners at swapped heights, so every path passes the column and the others.
# Not given by the paper, chosen here: the start and target positions, D = 0.5, E = 3.5 (the target
# square's 3-D diagonal is 2.87 m; the robust soft term acts within 0.5 m of E),
# noise 0.01 m, lambda 10, gamma 1, sensing radius 5 m, duration 20 s (the manoeuvre takes ~3 s).
name: four quadcopters around a column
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
  collision: {constraints: both, safety_distance: 0.5, gain: 10, plane: xy, sensing_radius: 5}
  connectivity: {constraints: both, max_distance: 3.5, gain: 1}
noise: {position_stddev: 0.01}
success: {formation_tolerance: 0.05}
