#!/usr/bin/env python3
"""What each column of a packed cell costs at each precision: the measurement
behind host pack's format 2 (host/src/compare/pack.rs).

Reads a format 1 cell file on stdin (full-precision diagnostics: the
committed packs before format 2), or a run directory's metrics.jsonl named
as the argument, and prints, per column, the gzip -9 size of its values one
per line written as format 2 writes them: lengths and returns exactly (an
f32's shortest decimal where the return is an f32), success as 0/1, the
update's episodes as steps, and each diagnostic rounded to 2, 3, 4 and 5
significant digits; then the columns' total at each precision (the
diagnostics at those digits, the entropy at one digit more). Python parses
metrics.jsonl exactly where the report's serde_json can land a return one
unit in the last place off (no f32 then): from metrics.jsonl the return
column comes out a few hundred bytes smaller than host pack's.

    git show 151b0fa:docs/results/paper/packed/ppo-n15-s0.csv.gz | python3 scripts/pack_digits.py
    python3 scripts/pack_digits.py runs/fs/cells/ppo-n15-s0/metrics.jsonl
"""
import csv
import gzip
import io
import json
import struct
import sys

csv.field_size_limit(1 << 30)
DIAGNOSTICS = ["clip_fraction", "active_clip_fraction", "policy_objective", "value_loss", "entropy"]


def f32_text(x):
    """The shortest decimal that reads back as x's f32, or None where x is no f32."""
    if struct.unpack("f", struct.pack("f", x))[0] != x:
        return None
    for digits in range(1, 10):
        text = f"{x:.{digits}g}"
        if struct.unpack("f", struct.pack("f", float(text)))[0] == x:
            return text
    return None


def exact(x):
    return f32_text(x) or repr(x)


def rounded(text, digits):
    if not text:
        return ""
    return repr(float(f"{float(text):.{digits - 1}e}"))


def size(values):
    return len(gzip.compress(("\n".join(values) + "\n").encode(), 9))


def text(value):
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(float(value))


if len(sys.argv) > 1:
    rows = []
    with open(sys.argv[1]) as f:
        for line in f:
            rec = json.loads(line)
            if rec.get("type") in ("episode", "update"):
                names = ["length", "return", "success", "episodes"] + DIAGNOSTICS
                row = {name: text(rec.get(name)) for name in names}
                row["episodes"] = str(rec.get("episodes", ""))
                rows.append(dict(row, row=rec["type"]))
else:
    rows = list(csv.DictReader(io.TextIOWrapper(gzip.GzipFile(fileobj=sys.stdin.buffer), newline="")))
eps = [r for r in rows if r["row"] == "episode"]
ups = [r for r in rows if r["row"] == "update"]
print(f"{len(eps)} episodes, {len(ups)} updates; gzip -9 bytes of each column alone")
exact_sizes = {
    "length": size([exact(float(r["length"])) for r in eps]),
    "return": size([exact(float(r["return"])) for r in eps]),
    "success": size(["1" if r["success"] == "true" else "0" for r in eps]),
}
steps, before = [], 0
for r in ups:
    steps.append(str(int(r["episodes"]) - before))
    before = int(r["episodes"])
exact_sizes["episodes"] = size(steps)
for name, bytes_ in exact_sizes.items():
    print(name, bytes_)
DIGITS = [2, 3, 4, 5, 6]
print("digits " + " ".join(f"{d:>6}" for d in DIGITS) + "   full")
table = {}
for name in DIAGNOSTICS:
    table[name] = [size([rounded(r[name], d) for r in ups]) for d in DIGITS]
    full = size([r[name] for r in ups])
    print(f"{name} " + " ".join(f"{c:>6}" for c in table[name][:-1]) + f" {'':>6} {full:>6}")
base = sum(exact_sizes.values())
for i, d in enumerate(DIGITS[:-1]):
    total = base + sum(table[n][i] for n in DIAGNOSTICS[:-1]) + table["entropy"][i + 1]
    print(f"total at {d} digits (entropy {d + 1}): {total}")
