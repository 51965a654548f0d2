#!/usr/bin/env python3
"""The lowest policy entropies of a packed study (host pack's packed/ folder).

Per cell: the mean over the updates of its last 100 episodes (what the
report's late entropy is), the lowest trailing 100-episode mean of its
update entropies (the entropy curve's smoothing), and the lowest single
update. Prints the minimum of each over all cells, and the cells.

    python3 scripts/entropy_extremes.py docs/results/paper/packed
"""
import bz2
import csv
import gzip
import os
import sys
from collections import defaultdict

csv.field_size_limit(1 << 30)
updates = defaultdict(list)  # cell -> [(episodes, entropy)]
episodes = {}


def read_columnar(records):
    """A format 3 or 2 file (host/src/compare/pack.rs): per cell a
    `cell,ID,E,U` record, then one record per column, `episodes` as steps
    from the previous update's count."""
    cell, columns = None, {}
    for rec in records:
        if rec[0] == "cell":
            cell = rec[1]
            episodes[cell] = int(rec[2])
        elif rec[0] == "entropy":
            done, rows = 0, []
            for step, h in zip(columns["episodes"], rec[1:]):
                done += int(step)
                if h:
                    rows.append((done, float(h)))
            updates[cell] = rows
        columns[rec[0]] = rec[1:]


for name in sorted(os.listdir(sys.argv[1])):
    if name.endswith(".csv.bz2"):
        opener = bz2.open
    elif name.endswith(".csv.gz"):
        opener = gzip.open
    else:
        continue
    with opener(os.path.join(sys.argv[1], name), "rt", newline="") as f:
        records = csv.reader(f)
        first = next(records)
        if first[0] == "format":
            read_columnar(records)
            continue
        # Format 1: one long table, a header row, then a row per record.
        for rec in csv.DictReader(f, fieldnames=first):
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
