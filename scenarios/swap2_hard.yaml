# Fig. 5 (a), (c): decentralized evasion between two quadcopters with the average hard constraint
# (Eq. 25) only, in the paper's formulation. The paper reports a minimum distance of 0.54 m, D = 0.5.
# Not given by the paper, chosen here: noise 0.01 m, lambda 10, gamma 1, height 1 m.
name: two-quadcopter swap (decentralized, average hard constraints only)
seed: 1
dt: 0.1
duration: 30
agents:
  - {position: [0, 0, 1], displacement: [2, 2, 0]}
  - {position: [2, 2, 1], displacement: [0, 0, 0]}
graph: complete
controller:
  formulation: paper
  architecture: decentralized
  velocity_limit: 3
  consensus_weight: 10
  control_weight: 1
  collision: {constraints: hard, safety_distance: 0.5, gain: 10, plane: xy}
  connectivity: {constraints: none}
noise: {position_stddev: 0.01}
success: {formation_tolerance: 0.05}
