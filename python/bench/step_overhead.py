#!/usr/bin/python3
"""Per-call overhead of fmpc.Controller.step over the C++ step, measured in the same calls.

Each call is timed from Python (time.perf_counter_ns around it) and, inside, the C++ step alone
(Controller._step_timed: steady_clock around Controller::step, the GIL released); the overhead is
the difference: argument parsing, GIL release and re-acquisition, the StepOutput. Quadcopter 0 of
the column scenario (Hp 15, Hu 10, 3 neighbours with plans, 3 sensed, 1 obstacle), as in
fmpc.run. Prints medians, p90 and max [us] and the machine's load (uptime).

    /usr/bin/python3 python/bench/step_overhead.py [--calls 20000] [--scenario scenarios/gazebo_column.yaml]
"""

import argparse
import pathlib
import subprocess
import time

import numpy as np

import fmpc


def main():
    root = pathlib.Path(__file__).resolve().parents[2]
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--calls", type=int, default=20000)
    ap.add_argument("--scenario", default=str(root / "scenarios" / "gazebo_column.yaml"))
    ap.add_argument("--rounds", type=int, default=5, help="rounds of calls; medians over all calls")
    args = ap.parse_args()

    sc = fmpc.load_scenario(args.scenario)
    ctrl = fmpc.Controller(sc.controller, sc.formation(0))
    x = sc.positions
    hu = sc.controller["control_horizon"]
    nb = sc.neighbours(0)
    msgs = [fmpc.AgentMessage(j, 0.0, x[j], 0.0, np.zeros((hu, 3))) for j in nb]
    sensed = [(j, x[j]) for j in nb]
    pos = x[0]
    obstacles = sc.obstacles
    step_timed = ctrl._step_timed
    clock = time.perf_counter_ns

    walls, cpps, reads = [], [], []
    for _ in range(args.rounds):
        for k in range(args.calls // args.rounds):
            t0 = clock()
            out, cpp = step_timed(time=0.0, position=pos, messages=msgs, sensed=sensed, obstacles=obstacles)
            t1 = clock()
            out.command, out.plan, out.predicted
            t2 = clock()
            walls.append(t1 - t0)
            cpps.append(cpp)
            reads.append(t2 - t1)
    walls, cpps, reads = (np.array(v[len(v) // 20:]) / 1000.0 for v in (walls, cpps, reads))  # [us], warm-up dropped
    over = walls - cpps

    def line(name, v):
        return f"{name:<34} median {np.median(v):8.2f}  p90 {np.percentile(v, 90):8.2f}  max {v.max():9.2f} us"

    print(f"Controller.step on {sc.name}, quadcopter 0, Hp {ctrl.prediction_horizon}, {len(walls)} calls")
    print(line("C++ step (inside the call)", cpps))
    print(line("Python call (wall)", walls))
    print(line("overhead = call - C++ step", over))
    print(line("reading command, plan, predicted", reads))
    print("uptime:", subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())


if __name__ == "__main__":
    main()
