#!/usr/bin/env python3
"""Multiwalker's solver variants: speed and random-episode length, side by side.

The variants are switched by environment variables that only a probe build
reads: `solver_variants.patch` beside this script adds them to
env_multiwalker (not to the shipped code). Build it in a scratch worktree:

    git worktree add /tmp/mw-probe HEAD && cd /tmp/mw-probe
    git apply scripts/multiwalker_probe/solver_variants.patch
    CARGO_TARGET_DIR=/tmp/mw-probe/target cargo build --release -p env_multiwalker
    python3 scripts/multiwalker_probe/solver_variants.py --bin /tmp/mw-probe/target/release/env-multiwalker

Each round runs `bench --steps 20000 --envs 1` once per variant, in turn, so
all see the same load; then each variant's `rollout --policy random
--episodes 200 --json` gives its mean length and 95% interval (Box2D's: 82.0
[70.7, 93.2], docs/measurements/multiwalker-fidelity-2026-12-24.md).
Prints every round, then per variant the median steps/s and its median
ratio to the shipped setting measured in the same round.
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys

VARIANTS = [
    ("shipped (8 sub-steps, impulse joints)", {}),
    ("1 sub-step", {"MW_SUB": "1"}),
    ("4 sub-steps", {"MW_SUB": "4"}),
    ("multibody joints after the start-up, 8 sub-steps", {"MW_MB": "1"}),
    ("multibody joints, 4 sub-steps", {"MW_MB": "1", "MW_SUB": "4"}),
    ("terrain beyond 6 m of every body disabled", {"MW_CULL": "6"}),
    ("collision groups instead of the contact hook", {"MW_GROUPS": "1"}),
    ("no stabilization pass", {"MW_STAB": "0"}),
]


def run(binary, args, env):
    out = subprocess.run([binary, *args], capture_output=True, text=True, env={**os.environ, **env})
    if out.returncode != 0:
        sys.exit(f"{binary} {' '.join(args)} failed:\n{out.stderr}")
    return out.stdout


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True, help="the probe build's env-multiwalker")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--episodes", type=int, default=200)
    args = ap.parse_args()
    speeds = {name: [] for name, _ in VARIANTS}
    for r in range(args.rounds):
        for name, env in VARIANTS:
            text = run(args.bin, ["bench", "--steps", "20000", "--envs", "1"], env)
            m = re.search(r"([0-9.]+) env steps/s", text)
            if not m:
                sys.exit(f"no steps/s in: {text}")
            speeds[name].append(float(m.group(1)))
        print(f"round {r}: " + ", ".join(f"{speeds[n][-1]:.0f}" for n, _ in VARIANTS), flush=True)
    base = speeds[VARIANTS[0][0]]
    print("| variant | env steps/s (median) | vs shipped (median of rounds) | random episode length |")
    print("|---|---:|---:|---|")
    for name, env in VARIANTS:
        ratio = statistics.median(s / b for s, b in zip(speeds[name], base))
        stats = json.loads(run(args.bin, ["rollout", "--policy", "random", "--episodes", str(args.episodes), "--json"], env))
        length = stats["length"]
        lo, hi = length["ci95"]
        print(f"| {name} | {statistics.median(speeds[name]):,.0f} | {ratio:.2f} | {length['mean']:.1f} [{lo:.1f}, {hi:.1f}] |")


if __name__ == "__main__":
    main()
