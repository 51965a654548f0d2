#!/usr/bin/env python3
"""Does a build retrain the faithful study's committed cells?

Compares the first episodes of freshly trained runs with the committed
packed cells: every episode's length, success and return (as f32) exactly,
and every update's entropy at the pack's 3 decimals. Exit 1 on a difference.

    target/release/host train --objective target/release/libppo.so --preset paper-faithful-mlp \\
      --set env.n_pistons=15 --set episodes=200 --param eps=0.2 \\
      --out '/tmp/idcheck/ppo-n15-s{seed}' --seeds 0,1 --quiet
    python3 scripts/faithful_identity.py /tmp/idcheck ppo-n15-s0 ppo-n15-s1
"""
import bz2
import csv
import json
import struct
import sys
from pathlib import Path

PACKED = Path(__file__).resolve().parent.parent / "docs/results/paper-faithful/packed"


def f32(x):
    return struct.unpack("f", struct.pack("f", float(x)))[0]


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    runs, cells = Path(sys.argv[1]), sys.argv[2:]
    same = True
    for cell in cells:
        with bz2.open(PACKED / f"{cell}.csv.bz2", "rt") as f:
            cols = {r[0]: r[1:] for r in csv.reader(f) if r}
        rows = [json.loads(l) for l in open(runs / cell / "metrics.jsonl")]
        eps = [r for r in rows if r.get("type") == "episode"]
        ups = [r for r in rows if r.get("type") == "update"]
        bad = [i for i, e in enumerate(eps)
               if int(cols["length"][i]) != e["length"]
               or int(cols["success"][i]) != int(e["success"])
               or f32(cols["return"][i]) != f32(e["return"])]
        badu = [i for i, u in enumerate(ups) if round(u["entropy"], 3) != float(cols["entropy"][i])]
        print(f"{cell}: {len(eps)} episodes, {len(bad)} differ; {len(ups)} updates, {len(badu)} entropies differ")
        same &= not bad and not badu
    sys.exit(0 if same else 1)


if __name__ == "__main__":
    main()
