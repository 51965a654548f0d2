#!/usr/bin/env python3
"""The lowest policy entropies of a packed study (host pack's packed/ folder).

Per cell: the mean over the updates of its last 100 episodes (what the
report's late entropy is), the lowest trailing 100-episode mean of its
update entropies (the entropy curve's smoothing), and the lowest single
update. Prints the minimum of each over all cells, and the cells.

    python3 scripts/entropy_extremes.py docs/results/paper/packed
"""
import csv
import gzip
import os
import sys
from collections import defaultdict

csv.field_size_limit(1 << 30)
updates = defaultdict(list)  # cell -> [(episodes, entropy)]
episodes = {}
for name in sorted(os.listdir(sys.argv[1])):
    if not name.endswith(".csv.gz"):
        continue
    with gzip.open(os.path.join(sys.argv[1], name), "rt", newline="") as f:
        for rec in csv.DictReader(f):
            if rec["row"] == "update" and rec["entropy"]:
                updates[rec["cell"]].append((int(rec["episodes"]), float(rec["entropy"])))
            elif rec["row"] == "cell":
                episodes[rec["cell"]] = int(rec["episode_rows"])

late, rolling, single = [], [], []
for cell, rows in updates.items():
    end = episodes[cell]
    tail = [h for e, h in rows if e > end - 100]
    late.append((sum(tail) / len(tail), cell))
    single.append(min((h, cell) for _, h in rows))
    lo, total, best = 0, 0.0, None
    for hi, (e, h) in enumerate(rows):
        total += h
        while rows[lo][0] <= e - 100:
            total -= rows[lo][1]
            lo += 1
        if e >= 100:
            mean = total / (hi - lo + 1)
            best = mean if best is None else min(best, mean)
    rolling.append((best, cell))

for name, values in [("late 100-episode mean", late), ("trailing 100-episode mean", rolling), ("single update", single)]:
    value, cell = min(values)
    print(f"lowest {name}: {value:.3f} nats ({cell})")
