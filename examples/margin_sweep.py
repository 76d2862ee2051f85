#!/usr/bin/python3
"""A parameter sweep: success rate against controller.collision.margin, over seeds, on threads.

Each run is fmpc.run on sc.with_overrides({"controller.collision.margin": m, "seed": s}); the
runs go to a thread pool, and fmpc.run releases the GIL, so they fly in parallel.

    /usr/bin/python3 examples/margin_sweep.py scenarios/table1_4.yaml --margins 0,0.05,0.1 --seeds 10
"""

import argparse
from concurrent.futures import ThreadPoolExecutor

import fmpc


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", nargs="?", default="scenarios/table1_4.yaml")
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
        return m, summary["success"], summary["min_agent_distance"]

    with ThreadPoolExecutor(args.threads) as pool:
        results = list(pool.map(fly, jobs))
    print(f"{base.name}: {args.seeds} seeds per margin")
    print(f"{'margin [m]':>10} {'success rate':>13} {'min distance [m]':>17}")
    for m in margins:
        rows = [r for r in results if r[0] == m]
        rate = 100.0 * sum(ok for _, ok, _ in rows) / len(rows)
        print(f"{m:>10.3f} {rate:>12.0f}% {min(d for _, _, d in rows):>17.3f}")


if __name__ == "__main__":
    main()
