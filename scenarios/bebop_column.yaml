# Sec. 4.3.2, Fig. 18-21: three Bebop 2.0 quadcopters, one of them (2, the orange one) hovering
# uncontrolled as the formation's anchor. The paper prints its adjacency with the SENDER as the
# row (the anchor's row [1 1 0]: it sends to both, receives from none); in our convention (row i =
# whom i receives from) that matrix is transposed: 0 receives from 1 and 2, 1 from 0 and 2.
# Paper values: Hp 15, Hu 10, k_d 1, gamma 1000, lambda adaptive 20..100 with e_r 3 (Eq. 34),
# a 4.75 m x 3 m workspace as hard constraints, no connectivity constraints.
# Not given by the paper, chosen here: the column position, the positions and the target triangle (Fig. 13 is not
# legible in our copy), D = 0.5, noise 0.01 m, height 1 m, and the velocity limit 0.3 m/s: the
# paper's +-0.03 m/s could not cover Fig. 15's 2-3 m paths in its ~40 s experiment.
# With gamma = 1000 the formation error decays by about 30 % per 10 s here: 180 s of flight.
name: three Bebops with a hovering anchor and a column
seed: 1
dt: 0.1
duration: 180
agents:
  - {position: [-1.8, -1.0, 1.0], displacement: [-1.5, 0.0, 0.0]}                    # green
  - {position: [1.5, -0.8, 1.0], displacement: [-0.75, -1.2, 0.0]}                   # blue
  - {position: [1.5, 0.8, 1.0], displacement: [0.0, 0.0, 0.0], controlled: false}    # orange, anchor
graph:
  adjacency:
    - [0, 1, 1]
    - [1, 0, 1]
    - [0, 0, 0]
obstacles:
  - {type: cylinder, center: [-1.1, -0.55], radius: 0.1}   # to the right of the green one, on its way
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
