#!/usr/bin/env python3
"""Per run directory: episodes until the rolling last-100 success first
reaches a target (default 0.9), the run's last-100 success, return and
length, its whole-run success and its wall time, from metrics.jsonl and
summary.json (python3 stdlib only).

    python3 scripts/learning_target.py RUN [RUN ...] [--target 0.9] [--window 100]
"""
import argparse
import json
import sys
from pathlib import Path


def episodes(run):
    rows = []
    with open(run / "metrics.jsonl") as f:
        for line in f:
            row = json.loads(line)
            if row.get("type") == "episode":
                rows.append(row)
    return rows


def first_reach(successes, window, target):
    """The episode count at which the mean of the last `window` successes
    is first >= target, or None."""
    total = sum(successes[:window])
    if len(successes) >= window and total >= target * window:
        return window
    for i in range(window, len(successes)):
        total += successes[i] - successes[i - window]
        if total >= target * window:
            return i + 1
    return None


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--target", type=float, default=0.9)
    p.add_argument("--window", type=int, default=100)
    a = p.parse_args()
    print(f"| run | episodes until the last-{a.window} success reaches {a.target} | "
          f"last-{a.window} success | return | length | whole-run success | wall time |")
    print("|---|---|---|---|---|---|---|")
    for run in a.runs:
        rows = episodes(run)
        if not rows:
            sys.exit(f"{run}: no episode rows in metrics.jsonl")
        s = [1 if r["success"] else 0 for r in rows]
        last = rows[-a.window:]
        hit = first_reach(s, a.window, a.target)
        summary = json.loads((run / "summary.json").read_text())
        print(f"| {run} | {hit if hit is not None else 'not reached'} | "
              f"{sum(s[-a.window:]) / len(last):.2f} | "
              f"{sum(r['return'] for r in last) / len(last):.1f} | "
              f"{sum(r['length'] for r in last) / len(last):.1f} | "
              f"{sum(s) / len(s):.3f} | {summary['wall_time_s']:.1f} s |")


if __name__ == "__main__":
    main()
