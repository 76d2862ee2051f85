# Sec. 4.1.3, Fig. 6: four quadcopters, decentralized architecture; two of them (0 and 1) must
# avoid each other crossing the square's diagonal, the other two (2 and 3) move straight out.
# `reference: dynamic` here; `fmpc experiment reference` also runs it with `predefined` (Eq. 33,
# T_r = 0.01 s) and compares path lengths.
# Not given by the paper, chosen here: the positions, D = 0.5, noise 0.01 m, lambda 10, gamma 1.
name: dynamic vs predefined reference (Fig. 6)
seed: 1
dt: 0.1
duration: 30
agents:
  - {position: [0, 0, 1], displacement: [2, 2, 0]}
  - {position: [2, 2, 1], displacement: [0, 0, 0]}
  - {position: [2, 0, 1], displacement: [2.5, -0.5, 0]}
  - {position: [0, 2, 1], displacement: [-0.5, 2.5, 0]}
graph: complete
controller:
  formulation: robust
  architecture: decentralized
  reference: dynamic
  velocity_limit: 3
  consensus_weight: 10
  control_weight: 1
  collision: {constraints: both, safety_distance: 0.5, gain: 10, plane: xy}
  connectivity: {constraints: none}
  reference_step: 0.01
noise: {position_stddev: 0.01}
success: {formation_tolerance: 0.05}
