#!/usr/bin/env python3
"""Two builds of the host side by side: the networks' kernels and the cpu
preset's training throughput, old and new binaries alternated.

    python3 scripts/old_vs_new.py --old OLD/target/release [--new target/release] [--rounds 3] [--threads N] [--presets cpu,paper]

Each round runs, for the old build then the new one (the order flips every
round, so neither always goes first on a warm or cold machine):

- `host bench backend --json --repeats R`: each workload's training step or
  inference in milliseconds (the MLP and the CNN, on every backend both
  builds have);
- `host bench train --preset P --json`: env steps per second of training
  (rollouts and updates) for each preset of `--presets` (default cpu), with
  the build's own PPO plugin.

It prints every round's figures and the medians over rounds of new / old
(below 1 for a kernel is faster; above 1 for throughput is faster). Build
the old commit in its own worktree and target directory first, e.g.

    git worktree add --detach /tmp/old <commit>
    (cd /tmp/old && CARGO_TARGET_DIR=/tmp/old-target cargo build --release --locked --workspace)
"""
import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def run_json(cmd):
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"{' '.join(map(str, cmd))} failed:\n{out.stderr}")
    return json.loads(out.stdout)


def kernels(release, repeats, threads):
    """{(workload, backend): ms} of `host bench backend`."""
    d = run_json([release / "host", "bench", "backend", "--json", "--repeats", str(repeats),
                  "--threads", str(threads)])
    return {(r["workload"], dev): ms for r in d["results"] for dev, ms in r["median_ms"].items()}


def train_throughput(release, preset, repeats, threads):
    """Env steps/s of `host bench train --preset PRESET` (its median repeat;
    the CNN's `paper` preset one update, measured once)."""
    cmd = [release / "host", "bench", "train", "--preset", preset, "--json",
           "--objective", release / "libppo.so"]
    cmd += ["--updates", "1", "--repeats", "1"] if preset == "paper" else ["--repeats", str(repeats)]
    if threads:
        cmd += ["--set", f"threads={threads}"]
    d = run_json(cmd)
    median = d["results"][0]["median"]
    return median["env_steps"] / median["seconds"]


def measure(release, presets, repeats, threads):
    steps = {p: train_throughput(release, p, repeats, threads) for p in presets}
    return kernels(release, repeats, threads), steps


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--old", type=Path, required=True, help="the old build's target/release")
    ap.add_argument("--new", type=Path, default=ROOT / "target/release")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--presets", default="cpu",
                    help="comma-separated presets of the training throughput; `paper` (the CNN, "
                         "about 100 s an update on this VM) measures one update")
    ap.add_argument("--threads", type=int, default=0,
                    help="the kernels' threads (0: the benchmarks' defaults, one per core); "
                         "1 keeps a busy machine's other process off the measured one's core")
    args = ap.parse_args()
    for release in (args.old, args.new):
        for f in ("host", "libppo.so"):
            if not (release / f).is_file():
                sys.exit(f"{release / f} is missing: build that commit with "
                         "`cargo build --release --locked --workspace` first")
    presets = args.presets.split(",")
    ratios, steps = {}, {p: [] for p in presets}
    for r in range(args.rounds):
        order = [("old", args.old), ("new", args.new)]
        if r % 2:
            order.reverse()
        got = {name: measure(release, presets, args.repeats, args.threads) for name, release in order}
        (k_old, t_old), (k_new, t_new) = got["old"], got["new"]
        print(f"round {r + 1} (first: {order[0][0]})")
        for key in sorted(k_old.keys() & k_new.keys()):
            ratio = k_new[key] / k_old[key]
            ratios.setdefault(key, []).append(ratio)
            print(f"  {key[0]} [{key[1]}]: old {k_old[key]:.2f} ms, new {k_new[key]:.2f} ms, "
                  f"new/old {ratio:.3f}")
        for p in presets:
            steps[p].append(t_new[p] / t_old[p])
            print(f"  {p} preset training: old {t_old[p]:,.4g} env steps/s, new {t_new[p]:,.4g}, "
                  f"new/old {t_new[p] / t_old[p]:.2f}")
    print(f"medians over {args.rounds} rounds (new / old):")
    for key, rs in sorted(ratios.items()):
        print(f"  {key[0]} [{key[1]}]: {statistics.median(rs):.3f} (kernel time)")
    for p in presets:
        print(f"  {p} preset training: {statistics.median(steps[p]):.2f} (env steps/s)")


if __name__ == "__main__":
    main()
