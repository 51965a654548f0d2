#!/usr/bin/env python3
"""Multiwalker's speed: the rapier2d port against the real multiwalker_v9, side by side.

Alternates ROUNDS rounds of the reference (`timing.py`: 5000 parallel steps of
3 walkers under uniform random actions, resets included, one process) and of
`env-multiwalker bench --envs 1` (the same: one environment, 3 walkers,
random actions, auto-resets included), so both see the same load, and prints
each round's steps per second, the ratio, and the medians.

With --box2d, each round also runs `timing.py --box2d` (the same loop with
Box2D's own `b2World.Step` timed) and prints the steps/s that Box2D's compiled step
alone would allow and the port's ratio to it: the reference's physics at its
iteration counts, without Python.

    python3 scripts/multiwalker_probe/speed_side_by_side.py [--rounds 5] [--python /tmp/mwvenv9/bin/python] [--bin PATH] [--box2d]

The port's binary is $CARGO_TARGET_DIR/release/env-multiwalker (target/ when
the variable is unset), or --bin.

The reference's venv: `python3 -m venv /tmp/mwvenv9 && /tmp/mwvenv9/bin/pip install
'pettingzoo[sisl]==1.27.0'` (README.md beside this script).
"""
import argparse
import os
import re
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from port_binary import default_bin  # noqa: E402


def run(cmd, pattern):
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"{' '.join(map(str, cmd))} failed:\n{out.stderr}")
    m = re.search(pattern, out.stdout)
    if not m:
        sys.exit(f"no steps/s in the output of {' '.join(map(str, cmd))}:\n{out.stdout}")
    return float(m.group(1))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--python", default="/tmp/mwvenv9/bin/python")
    ap.add_argument("--bin", default=default_bin())
    ap.add_argument("--box2d", action="store_true", help="also time Box2D's own step (timing.py --box2d)")
    args = ap.parse_args()
    if not os.access(args.bin, os.X_OK):
        sys.exit(f"no port binary at {args.bin}: build it with cargo build --release -p env_multiwalker (or pass --bin)")
    reference, port, box2d = [], [], []
    for i in range(args.rounds):
        ref = run([args.python, HERE / "timing.py"], r"([0-9.]+) steps/s incl\. resets")
        ours = run([args.bin, "bench", "--steps", "20000", "--envs", "1"], r"([0-9.]+) env steps/s")
        reference.append(ref)
        port.append(ours)
        line = f"round {i}: reference {ref:.0f} steps/s, port {ours:.0f} steps/s, ratio {ours / ref:.1f}"
        if args.box2d:
            alone = run([args.python, HERE / "timing.py", "--box2d"], r"Step alone would allow ([0-9.]+) steps/s")
            box2d.append(alone)
            line += f"; Box2D's Step alone {alone:.0f} steps/s, port/that {ours / alone:.2f}"
        print(line, flush=True)
    ratios = [p / r for p, r in zip(port, reference)]
    print(
        f"median: reference {statistics.median(reference):.0f} steps/s, "
        f"port {statistics.median(port):.0f} steps/s, ratio {statistics.median(ratios):.1f}"
    )
    if box2d:
        alone = statistics.median(p / b for p, b in zip(port, box2d))
        print(f"median: Box2D's Step alone {statistics.median(box2d):.0f} steps/s, port/that {alone:.2f}")


if __name__ == "__main__":
    main()
