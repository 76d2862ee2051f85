# Issue 14: six quadcopters change formation in flight, square -> line -> hexagon, slots
# reassigned each time (assign: optimal), to take a gap between two columns in single file
# behind a virtual leader. Not from the paper (formation change in flight is its future work):
# every number here is ours. The "square" is six points on a 2 m square (corners and the
# midpoints of two sides), the line 1 m spacing along x (5 m long), the hexagon radius 1.2 m.
# The columns (radius 0.3 m) at x = 7, y = +-1.3 leave |y| <= 0.5 m to a quadcopter kept D from
# both. Complete graph, D = 0.5, E = 7 (the line is 5 m long; at E = 6 the robust connectivity
# polytopes, centred on the current midpoints, held the moving line 0.22 m behind its leader),
# noise 0.01 m, lambda 10, gamma 1, leader gain 5 (with gain 1 the five neighbours' plans, which
# end at rest, held the moving line 0.145 m behind its leader; gain 5: 0.003 m).
name: square to line to hexagon through a gap
seed: 1
dt: 0.1
duration: 45
agents:
  - {position: [-1, -1, 1], displacement: [-1, -1, 0]}
  - {position: [0, -1, 1], displacement: [0, -1, 0]}
  - {position: [1, -1, 1], displacement: [1, -1, 0]}
  - {position: [1, 1, 1], displacement: [1, 1, 0]}
  - {position: [0, 1, 1], displacement: [0, 1, 0]}
  - {position: [-1, 1, 1], displacement: [-1, 1, 0]}
graph: complete
obstacles:
  - {type: cylinder, center: [7, 1.3], radius: 0.3}
  - {type: cylinder, center: [7, -1.3], radius: 0.3}
controller:
  formulation: robust
  architecture: distributed
  consensus_weight: 10
  control_weight: 1
  velocity_limit: 2
  collision: {constraints: both, safety_distance: 0.5, gain: 10, plane: xy}
  connectivity: {constraints: both, max_distance: 7, gain: 1}
noise: {position_stddev: 0.01}
success: {formation_tolerance: 0.05}
mission:
  leader: {position: [0, 0, 1], speed: 0.5, informed: all, gain: 5}
  events:
    - {at: 1, formation: [[-2.5, 0, 0], [-1.5, 0, 0], [-0.5, 0, 0], [0.5, 0, 0], [1.5, 0, 0], [2.5, 0, 0]], assign: optimal}
    - {at: 8, goal: [14, 0, 1]}
    - {at: 37, formation: [[1.2, 0, 0], [0.6, 1.039230, 0], [-0.6, 1.039230, 0], [-1.2, 0, 0], [-0.6, -1.039230, 0], [0.6, -1.039230, 0]], assign: optimal}
