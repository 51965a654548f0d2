#!/usr/bin/env python3
"""Rollout cost per env step of continuous against discrete Pistonball.

Runs `host bench train` for discrete and continuous actions in alternation
(ROUNDS rounds, so both see the same load), and prints, per round, the
rollout's microseconds per env step (the environments' and the
inference's shares of the measured time, over the env steps) and the
ratio continuous / discrete, then the medians.

    python3 scripts/continuous_rollout_cost.py [--rounds 5] [--preset cpu] [--set KEY=VALUE ...]

By default both MLPs infer on the fused learner's forward pass
(`TrainConfig::fused_inference`; a continuous policy still updates on
burn's learner); `--set model.learner=burn` puts both on burn's.
"""
import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HOST = ROOT / "target/release/host"
PLUGIN = ROOT / "target/release/libppo.so"


def rollout_us_per_step(preset, sets, continuous):
    cmd = [str(HOST), "bench", "train", "--preset", preset, "--updates", "10",
           "--repeats", "3", "--objective", str(PLUGIN), "--json",
           "--set", f"env.continuous={'true' if continuous else 'false'}"]
    for s in sets:
        cmd += ["--set", s]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{out.stderr}")
    median = json.loads(out.stdout)["results"][0]["median"]
    rollout_s = median["seconds"] * (median["env_share"] + median["inference_share"])
    return 1e6 * rollout_s / median["env_steps"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--preset", default="cpu")
    ap.add_argument("--set", action="append", default=[])
    args = ap.parse_args()
    ratios, disc, cont = [], [], []
    for r in range(args.rounds):
        d = rollout_us_per_step(args.preset, args.set, False)
        c = rollout_us_per_step(args.preset, args.set, True)
        disc.append(d)
        cont.append(c)
        ratios.append(c / d)
        print(f"round {r}: discrete {d:.1f} us/step, continuous {c:.1f} us/step, ratio {c / d:.3f}")
    print(f"median: discrete {statistics.median(disc):.1f} us/step, continuous "
          f"{statistics.median(cont):.1f} us/step, ratio {statistics.median(ratios):.3f}")


if __name__ == "__main__":
    main()
