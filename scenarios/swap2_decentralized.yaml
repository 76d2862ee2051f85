# Fig. 3 (right) and Fig. 4 (bottom): two quadcopters on opposite corners of a 2 m square swap corners,
# decentralized architecture, hard and soft collision constraints. Sec. 4.1.
# Not given by the paper, chosen here: noise 0.01 m, lambda 10, gamma 1, height 1 m.
name: two-quadcopter swap (decentralized, both constraints)
seed: 1
dt: 0.1
duration: 30
agents:
  - {position: [0, 0, 1], displacement: [2, 2, 0]}
  - {position: [2, 2, 1], displacement: [0, 0, 0]}
graph: complete
controller:
  formulation: robust
  architecture: decentralized
  velocity_limit: 3                 # Fig. 4: [-3, 3]
  consensus_weight: 10
  control_weight: 1
  collision: {constraints: both, safety_distance: 0.5, gain: 10, plane: xy}
  connectivity: {constraints: none}
noise: {position_stddev: 0.01}
success: {formation_tolerance: 0.05}
