#!/usr/bin/python3
"""A parameter sweep: success rate, separation and time to the formation against
controller.collision.margin, over seeds, on threads.

Each run is fmpc.run on sc.with_overrides({"controller.collision.margin": m, "seed": s}); the
runs go to a thread pool, and fmpc.run releases the GIL, so they fly in parallel.

    /usr/bin/python3 examples/margin_sweep.py scenarios/table1_8.yaml --margins 0,0.05,0.1,0.2 --seeds 10
"""

import argparse
import statistics
from concurrent.futures import ThreadPoolExecutor

import fmpc


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", nargs="?", default="scenarios/table1_8.yaml")
    ap.add_argument("--margins", default="0,0.02,0.05,0.1", help="collision.margin values [m], comma-separated")
    ap.add_argument("--seeds", type=int, default=10, help="runs per margin (seeds 1..N)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--duration", type=float, default=None, help="fly this long instead [s]")
    args = ap.parse_args()

    base = fmpc.load_scenario(args.scenario)
    if args.duration is not None:
        base = base.with_overrides({"duration": args.duration})
    margins = [float(m) for m in args.margins.split(",")]
    jobs = [(m, s) for m in margins for s in range(1, args.seeds + 1)]

    def fly(job):
        m, s = job
        summary = fmpc.run(base.with_overrides({"controller.collision.margin": m, "seed": s}), predicted=False).summary
        converged = summary["converged_step"]  # None if never
        return m, summary["success"], summary["min_agent_distance"], None if converged is None else converged * base.dt

    with ThreadPoolExecutor(args.threads) as pool:
        results = list(pool.map(fly, jobs))
    print(f"{base.name}: {args.seeds} seeds per margin")
    print(f"{'margin [m]':>10} {'success rate':>13} {'min distance [m]':>17} {'median time [s]':>16}")
    for m in margins:
        rows = [r for r in results if r[0] == m]
        rate = 100.0 * sum(r[1] for r in rows) / len(rows)
        times = sorted(r[3] for r in rows if r[3] is not None)
        median = f"{statistics.median(times):16.1f}" if times else f"{'-':>16}"
        print(f"{m:>10.3f} {rate:>12.0f}% {min(r[2] for r in rows):>17.3f} {median}")


if __name__ == "__main__":
    main()
