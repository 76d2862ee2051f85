#!/usr/bin/env python3
"""Plots DIR/swap.csv (fmpc experiment swap): minimum distance and makespan against the number
of quadcopters, one line per shape and architecture; writes DIR/swap.png."""
import csv
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt


def main(out):
    rows = list(csv.DictReader(open(f"{out}/swap.csv")))
    fig, (ax_d, ax_m) = plt.subplots(1, 2, figsize=(11, 4))
    groups = {}
    for r in rows:
        groups.setdefault((r["shape"], r["architecture"], r["drop"], r["delay"]), []).append(r)
    for (shape, arch, drop, delay), rs in groups.items():
        rs.sort(key=lambda r: int(r["agents"]))
        n = [int(r["agents"]) for r in rs]
        label = f"{shape}, {arch}" + (f", drop {drop}, delay {delay} s" if float(drop) or float(delay) else "")
        ax_d.plot(n, [float(r["min_distance"]) for r in rs], "o-", label=label)
        ms = [float(r["makespan_median_s"]) if r["makespan_median_s"] else float("nan") for r in rs]
        line, = ax_m.plot(n, ms, "o-", label=label)
        ax_m.plot(n, [float(r["makespan_lower_bound_s"]) for r in rs], ":", color=line.get_color())
    d = 0.5
    ax_d.axhline(d, color="red", lw=1, label="D")
    for ax in (ax_d, ax_m):
        ax.set_xscale("log", base=2)
        ax.set_xlabel("quadcopters")
        ax.grid(alpha=0.3)
    ax_d.set_ylabel("minimum distance over every instant [m]")
    ax_m.set_ylabel("makespan median [s] (dotted: 2R / v)")
    ax_d.legend(fontsize=7)
    ax_m.legend(fontsize=7)
    fig.suptitle("Antipodal swaps")
    fig.tight_layout()
    fig.savefig(f"{out}/swap.png", dpi=110)


if __name__ == "__main__":
    main(sys.argv[1])
