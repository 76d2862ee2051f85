# Table 1 case: 4 quadcopters on corners of a 2 m square, each going to the opposite corner.
# Sec. 4.1.2: `fmpc experiment table1` loads this file and sets
# controller.formulation, controller.architecture and controller.collision.constraints per cell,
# and runs it with seeds 1..N (runs differ by noise only).
# Not given by the paper, chosen here: D = 0.5 (Fig. 5), noise 0.01 m, lambda 10, gamma 1,
# velocity limit 3 (Fig. 4), height 1 m, connectivity off (Table 1 is about evasion), 20 s, and
# "goal reached" = formation error within 0.1 m: the paper formulation's soft terms act at every
# distance and shift its equilibrium by 6-8 cm with 3-4 quadcopters (0.005 m in the robust one).
name: "table 1: 4 quadcopters, corners of a 2 m square"
seed: 1
dt: 0.1
duration: 20
agents:
  - {position: [0, 0, 1], displacement: [2, 2, 0]}
  - {position: [2, 0, 1], displacement: [0, 2, 0]}
  - {position: [2, 2, 1], displacement: [0, 0, 0]}
  - {position: [0, 2, 1], displacement: [2, 0, 0]}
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
