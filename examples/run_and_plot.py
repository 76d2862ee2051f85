#!/usr/bin/python3
"""Run a scenario with fmpc.run and plot its x-y paths and the distances between quadcopters.

    /usr/bin/python3 examples/run_and_plot.py scenarios/gazebo_column.yaml --out column.png
"""

import argparse

import matplotlib

matplotlib.use("Agg")  # files only: no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import fmpc  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", nargs="?", default="scenarios/gazebo_column.yaml")
    ap.add_argument("--out", default="paths.png", help="the figure (PNG)")
    ap.add_argument("--duration", type=float, default=None, help="fly this long instead [s]")
    args = ap.parse_args()

    sc = fmpc.load_scenario(args.scenario)
    if args.duration is not None:
        sc = sc.with_overrides({"duration": args.duration})
    res = fmpc.run(sc)
    x = res.positions  # (steps, agents, 3) [m]
    n = x.shape[1]
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    dist = np.stack([np.linalg.norm(x[:, i] - x[:, j], axis=1) for i, j in pairs], axis=1)

    fig, (paths, gaps) = plt.subplots(1, 2, figsize=(11, 4.5))
    for i in range(n):
        paths.plot(x[:, i, 0], x[:, i, 1], label=f"quadcopter {i}")
        paths.plot(x[0, i, 0], x[0, i, 1], "o", color=paths.lines[-1].get_color())
    for ob in sc.obstacles:
        if ob.type in ("cylinder", "sphere"):
            paths.add_patch(plt.Circle(ob.center[:2], ob.radius, color="grey", alpha=0.5))
    paths.set(xlabel="x [m]", ylabel="y [m]", title=sc.name, aspect="equal")
    paths.legend(fontsize="small")
    gaps.plot(res.t, dist.min(axis=1), label="closest pair")
    gaps.axhline(sc.get("controller.collision.safety_distance"), color="red", linestyle="--", label="safety distance D")
    gaps.set(xlabel="t [s]", ylabel="distance [m]", title="separation")
    gaps.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    s = res.summary
    print(f"{sc.name}: {'success' if s['success'] else 'failure'}, {len(res.t)} steps, "
          f"min distance {dist.min():.3f} m; figure {args.out}")


if __name__ == "__main__":
    main()
