#!/usr/bin/env bash
# Compares the benchmarks of the working tree against a git revision, on this machine, in one run.
#
#   scripts/bench_compare.sh REV [step|swarm|both] [extra fmpc bench args...]
#
# REV is any revision of this repository (main, HEAD~3, a commit id). The script builds REV
# (a clone checked out at that commit, in build/compare-old/<commit>, kept for the next call) and
# the working tree as it is, uncommitted changes included (build/compare), both with the release
# preset's flags and only the `fmpc` target, then runs `fmpc bench <kind> --json` for each,
# alternating old/new/old/new so that machine noise hits both alike, and prints the median of
# the two runs of each figure and the ratio new/old (< 1 is faster for times; > 1 is better for
# realtime_factor). Extra arguments go to every `fmpc bench` call, so with `both` give only
# options that both benchmarks accept. Examples (docs/simulation.md, "Comparing revisions"):
#   scripts/bench_compare.sh main step
#   scripts/bench_compare.sh HEAD~3 swarm --agents 100,1000 --steps 50
# The first call builds two trees (minutes on two cores); later calls rebuild incrementally.
# Timing figures are ratios of the same run: report `uptime` beside them.
set -euo pipefail
usage="usage: bench_compare.sh REV [step|swarm|both] [extra fmpc bench args...]"
rev=${1:?$usage}
kind=${2:-step}
case "$kind" in
  step | swarm | both) ;;
  *) echo "bench_compare: unknown benchmark '$kind' ($usage)" >&2; exit 2 ;;
esac
shift $(($# >= 2 ? 2 : 1))
root=$(cd "$(dirname "$0")/.." && pwd)
commit=$(git -C "$root" rev-parse --verify -q "$rev^{commit}") || { echo "bench_compare: unknown revision '$rev'" >&2; exit 2; }
old=$root/build/compare-old/$commit
new=$root/build/compare
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

if [ ! -d "$old/.git" ]; then
  echo "bench_compare: cloning $rev ($commit) into $old" >&2
  rm -rf "$old"
  mkdir -p "$(dirname "$old")"
  git clone -q --no-checkout "$root" "$old"
  git -C "$old" checkout -q --detach "$commit"
fi
# The viewer's configure step wants its npm packages (not built here): the working tree's serve.
if [ -d "$root/viewer/node_modules" ] && [ -d "$old/viewer" ] && [ ! -e "$old/viewer/node_modules" ]; then
  ln -s "$root/viewer/node_modules" "$old/viewer/node_modules"
fi
# The release preset's flags (CMakePresets.json), without tests and benchmark programs.
for dir in "$old" "$root"; do
  bin=$dir/build/compare; [ "$dir" = "$root" ] && bin=$new
  echo "bench_compare: building $bin" >&2
  cmake -S "$dir" -B "$bin" -G Ninja -DCMAKE_BUILD_TYPE=Release "-DCMAKE_CXX_FLAGS_RELEASE=-O3 -DNDEBUG -march=x86-64-v2" \
        -DFMPC_BUILD_TESTS=OFF -DFMPC_BUILD_BENCHMARKS=OFF >"$tmp/configure.log" 2>&1 || { cat "$tmp/configure.log" >&2; exit 1; }
  cmake --build "$bin" --target fmpc -j2 >"$tmp/build.log" 2>&1 || { tail -40 "$tmp/build.log" >&2; exit 1; }
done

kinds=("$kind")
[ "$kind" = both ] && kinds=(step swarm)
echo "bench_compare: load before: $(uptime)"
for k in "${kinds[@]}"; do
  for round in 1 2; do
    for side in old new; do
      bin=$new; [ $side = old ] && bin=$old/build/compare
      "$bin/apps/fmpc" bench "$k" --json "$tmp/$k-$side-$round.json" "$@" >"$tmp/$k-$side-$round.txt" ||
        { cat "$tmp/$k-$side-$round.txt" >&2; echo "bench_compare: fmpc bench $k failed ($side)" >&2; exit 1; }
    done
  done
  /usr/bin/python3 - "$tmp" "$k" "$rev" <<'PY'
import json, sys, statistics
tmp, kind, rev = sys.argv[1:]
def flatten(d, prefix=""):
    out = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(flatten(v, f"{prefix}.{k}" if prefix else k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            if isinstance(v, dict):
                key = f"{prefix}[{v.get('agents', i)}]"
                out.update(flatten({kk: vv for kk, vv in v.items() if kk != 'agents'}, key))
            else:
                out.update(flatten(v, f"{prefix}[{i}]"))
    elif isinstance(d, bool):
        pass
    elif isinstance(d, (int, float)):
        out[prefix] = float(d)
    return out
runs = {side: [flatten(json.load(open(f"{tmp}/{kind}-{side}-{r}.json"))) for r in (1, 2)] for side in ("old", "new")}
print(f"{kind}: working tree (new) vs {rev} (old), median of 2 alternating runs each")
print(f"{'figure':40s} {'old':>12s} {'new':>12s} {'new/old':>8s}")
for key in sorted(runs["old"][0]):
    if not all(key in x for x in runs["old"] + runs["new"]):
        continue
    o = statistics.median(x[key] for x in runs["old"])
    n = statistics.median(x[key] for x in runs["new"])
    ratio = f"{n / o:8.3f}" if o else f"{'-':>8s}"
    print(f"{key:40s} {o:12.3f} {n:12.3f} {ratio}")
PY
done
echo "bench_compare: load after: $(uptime)"
