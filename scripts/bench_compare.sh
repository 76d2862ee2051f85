#!/usr/bin/env bash
# Compares the benchmarks of the working tree against a git revision, on this machine, in one run.
#
#   scripts/bench_compare.sh REV [step|swarm|both] [extra fmpc bench args...]
#
# Builds REV (fresh clone into a temporary folder, release preset, only the fmpc target) and the
# working tree, then runs `fmpc bench <kind> --json` for each, alternating A/B/A/B so that machine
# noise hits both alike, and prints new/old ratios of every figure (< 1 is faster for times,
# > 1 is better for the real-time factor). Run it before merging performance work, for example:
#   scripts/bench_compare.sh main step
set -euo pipefail
rev=${1:?usage: bench_compare.sh REV [step|swarm|both] [args...]}
kind=${2:-step}
shift $(( $# >= 2 ? 2 : 1 ))
root=$(cd "$(dirname "$0")/.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

echo "bench_compare: building $rev in $tmp/old" >&2
git -C "$root" rev-parse --verify -q "$rev^{commit}" >/dev/null || { echo "bench_compare: unknown revision '$rev'" >&2; exit 2; }
git clone -q "$root" "$tmp/old"
git -C "$tmp/old" checkout -q "$rev"
for dir in "$tmp/old" "$root"; do
  cmake -S "$dir" -B "$dir/build/compare" -G Ninja -DCMAKE_BUILD_TYPE=Release -DFMPC_BUILD_TESTS=OFF \
        -DFMPC_BUILD_BENCHMARKS=OFF >/dev/null
  cmake --build "$dir/build/compare" --target fmpc -j2 >/dev/null
done

kinds=("$kind")
[ "$kind" = both ] && kinds=(step swarm)
for k in "${kinds[@]}"; do
  for round in 1 2; do
    for side in old new; do
      dir=$root; [ $side = old ] && dir=$tmp/old
      "$dir/build/compare/apps/fmpc" bench "$k" --json "$tmp/$k-$side-$round.json" "$@" >/dev/null
    done
  done
  /usr/bin/python3 - "$tmp" "$k" "$rev" <<'PY'
import json, sys, statistics
tmp, kind, rev = sys.argv[1:]
def load(side):
    return [json.load(open(f"{tmp}/{kind}-{side}-{r}.json")) for r in (1, 2)]
def flatten(d, prefix=""):
    out = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(flatten(v, f"{prefix}.{k}" if prefix else k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            key = f"{prefix}[{v.get('agents', i)}]" if isinstance(v, dict) else f"{prefix}[{i}]"
            out.update(flatten({kk: vv for kk, vv in v.items() if kk != 'agents'} if isinstance(v, dict) else v, key))
    elif isinstance(d, (int, float)):
        out[prefix] = float(d)
    return out
old = [flatten(x) for x in load("old")]
new = [flatten(x) for x in load("new")]
print(f"{kind}: working tree vs {rev} (median of 2 alternating runs each)")
print(f"{'figure':40s} {'old':>12s} {'new':>12s} {'new/old':>8s}")
for key in sorted(old[0]):
    if key not in new[0]:
        continue
    o = statistics.median(x[key] for x in old)
    n = statistics.median(x[key] for x in new)
    ratio = n / o if o else float('nan')
    print(f"{key:40s} {o:12.3f} {n:12.3f} {ratio:8.3f}")
PY
done
