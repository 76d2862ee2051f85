#!/usr/bin/python3
"""Your own simulator: one fmpc.Controller per quadcopter in a loop of your own.

The loop passes each controller what `fmpc run` passes it (docs/python.md, "your own
simulator"): at step k (t_k = k dt) quadcopter i receives, from every graph neighbour j, the
message (j, t_k, x_j(k) + noise, plan stamp t_{k-1}, plan U_j*(k-1)) - no plan at k = 0 nor in the
decentralized architecture - senses the other quadcopters within the sensing radius, nearest
first (the nearest max_sensed and, robust, every one within the controller's safety_reach), and
sees the obstacles within it; all compute u(k), then all move. With the kinematic
vehicle x(k+1) = x(k) + T u(k) (Eq. 6) it flies fmpc.run's trajectory to the last bit; --vehicle lag
flies a different vehicle, a first-order velocity lag v' = (u - v) / tau, that the controller
does not know about.

    /usr/bin/python3 examples/own_simulator.py scenarios/gazebo_column.yaml --vehicle lag --tau 0.3
"""

import argparse
import math

import numpy as np

import fmpc


class Kinematic:
    """x(k+1) = x(k) + T u(k): the model the controller plans with (the simulator's kinematic plant)."""

    def __init__(self, positions):
        self.x = np.array(positions, dtype=float)

    def advance(self, u, dt):
        self.x = self.x + dt * u


class FirstOrderLag:
    """Velocity follows the command with time constant tau [s]: v' = (u - v) / tau, exact over a period."""

    def __init__(self, positions, tau):
        self.x = np.array(positions, dtype=float)
        self.v = np.zeros_like(self.x)
        self.tau = tau

    def advance(self, u, dt):
        a = math.exp(-dt / self.tau)
        # x(t + dt) = x + u dt + (v - u) tau (1 - a), v(t + dt) = u + (v - u) a
        self.x = self.x + u * dt + (self.v - u) * self.tau * (1.0 - a)
        self.v = u + (self.v - u) * a


def plane_distance(a, b, planar):
    d = a - b
    return math.sqrt(d[0] * d[0] + d[1] * d[1]) if planar else math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])


def fly(sc, vehicle=None, steps=None):
    """Flies scenario sc with one fmpc.Controller per quadcopter; returns (positions, commands)
    of steps 0..K, (K + 1, n, 3) [m] and [m/s]. vehicle: an object with .x (n, 3) and
    .advance(u, dt) (default: Kinematic, which reproduces fmpc.run)."""
    if sc.get("controller.second_pass") or sc.get("dynamics.model") != "kinematic":
        raise ValueError("this loop passes one round of messages per step to kinematic-model scenarios")
    if sc.get("network.drop") > 0 or sc.get("network.delay") > 0:
        raise ValueError("this loop delivers every message at once (network: drop 0, delay 0)")
    n, dt = sc.size, sc.dt
    K = sc.steps if steps is None else min(steps, sc.steps)
    cs = sc.controller
    hu = cs["control_horizon"]
    distributed = cs["architecture"] == "distributed"
    radius = cs["collision"]["sensing_radius"]
    max_sensed, max_obstacles = cs["max_sensed"], cs["max_obstacles"]
    robust = cs["formulation"] == "robust"
    planar = sc.planar
    see_all_obstacles = math.isinf(radius) or not sc.obstacles
    vehicle = vehicle or Kinematic(sc.positions)
    ctrls = [fmpc.Controller(sc.controller, sc.formation(i)) if a.controlled else None for i, a in enumerate(sc.agents)]
    nbrs = [sc.neighbours(i) for i in range(n)]
    zero_plan = np.zeros((hu, 3))
    # The plans of step k-1, as the neighbours broadcast them (uncontrolled: a zero plan).
    plans = [zero_plan if c is None else np.zeros((0, 3)) for c in ctrls]
    xs, us = [], []
    for k in range(K + 1):
        t = k * dt
        x = vehicle.x
        plan_stamp = (k - 1) * dt if k > 0 else 0.0
        u = np.zeros((n, 3))
        new_plans = list(plans)
        for i, ctrl in enumerate(ctrls):
            if ctrl is None:
                continue
            heard = {}
            for j in nbrs[i]:
                heard[j] = x[j] + sc.measurement_noise(k, i, j)
            messages = [fmpc.AgentMessage(j, t, heard[j], plan_stamp, plans[j] if distributed else ()) for j in nbrs[i]]
            near = sorted((d, j) for j in range(n) if j != i and (d := plane_distance(x[j], x[i], planar)) <= radius)
            count = max_sensed
            if robust:  # the nearest max_sensed, and every one within the safety cells' reach
                count = min(max(max_sensed, sum(d <= ctrl.safety_reach for d, _ in near)), ctrl.sensing_capacity)
            sensed = [(j, heard[j] if j in heard else x[j] + sc.measurement_noise(k, i, j)) for _, j in near[:count]]
            if see_all_obstacles:
                obstacles = sc.obstacles
            else:
                seen = sorted((d, o) for o, ob in enumerate(sc.obstacles) if (d := ob.clearance(x[i], planar)) <= radius)
                obstacles = [sc.obstacles[o] for _, o in seen[:max_obstacles]]
            out = ctrl.step(time=t, position=x[i], messages=messages, sensed=sensed, obstacles=obstacles)
            u[i] = out.command
            new_plans[i] = np.array(out.plan[:hu])  # a copy: the view is valid until the next step
        plans = new_plans
        xs.append(np.array(x))
        us.append(u)
        if k < K:
            vehicle.advance(u, dt)
    return np.array(xs), np.array(us)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", nargs="?", default="scenarios/gazebo_column.yaml")
    ap.add_argument("--vehicle", choices=["kinematic", "lag"], default="lag")
    ap.add_argument("--tau", type=float, default=0.3, help="velocity time constant of the lag vehicle [s]")
    ap.add_argument("--steps", type=int, default=None, help="stop after this many steps")
    args = ap.parse_args()
    sc = fmpc.load_scenario(args.scenario)
    vehicle = FirstOrderLag(sc.positions, args.tau) if args.vehicle == "lag" else Kinematic(sc.positions)
    xs, _ = fly(sc, vehicle, args.steps)
    ref = fmpc.run(sc, predicted=False)
    steps = min(len(xs), len(ref.positions))
    gap = np.abs(xs[:steps] - ref.positions[:steps]).max()
    d = np.linalg.norm(xs[:, :, None, :] - xs[:, None, :, :], axis=-1)
    d[:, np.arange(sc.size), np.arange(sc.size)] = np.inf
    z = xs - sc.displacements[None]
    error = np.linalg.norm(z[-1][:, None] - z[-1][None], axis=-1).max()
    print(f"{args.vehicle} vehicle: {len(xs) - 1} steps, min distance {d.min():.3f} m, "
          f"final formation error {error:.4f} m, max |x - fmpc.run's x| {gap:.3g} m")


if __name__ == "__main__":
    main()
