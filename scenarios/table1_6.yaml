# Table 1 case: beyond the paper, 6 quadcopters on a circle of radius sqrt(2) m (through the corners of the 2 m square) swapping antipodes.
# Sec. 4.1.2: `fmpc experiment table1` loads this file and sets
# controller.formulation, controller.architecture and controller.collision.constraints per cell,
# and runs it with seeds 1..N (runs differ by noise only).
# Not given by the paper, chosen here: D = 0.5 (Fig. 5), noise 0.01 m, lambda 10, gamma 1,
# velocity limit 3 (Fig. 4), height 1 m, connectivity off (Table 1 is about evasion), 20 s, and
# "goal reached" = formation error within 0.1 m: the paper formulation's soft terms act at every
# distance and shift its equilibrium by 6-8 cm with 3-4 quadcopters (0.005 m in the robust one).
name: "table 1: 6 quadcopters swapping antipodes on a circle"
seed: 1
dt: 0.1
duration: 20
agents:
  - {position: [2.414214, 1, 1], displacement: [-0.414214, 1, 0]}
  - {position: [1.707107, 2.224745, 1], displacement: [0.292893, -0.224745, 0]}
  - {position: [0.292893, 2.224745, 1], displacement: [1.707107, -0.224745, 0]}
  - {position: [-0.414214, 1, 1], displacement: [2.414214, 1, 0]}
  - {position: [0.292893, -0.224745, 1], displacement: [1.707107, 2.224745, 0]}
  - {position: [1.707107, -0.224745, 1], displacement: [0.292893, 2.224745, 0]}
graph: complete
controller:
  formulation: robust
  architecture: distributed
  velocity_limit: 3
  consensus_weight: 10
  control_weight: 1
  collision: {constraints: both, safety_distance: 0.5, gain: 10, plane: xy}
  connectivity: {constraints: none}
noise: {position_stddev: 0.01}
success: {formation_tolerance: 0.1}
