#!/usr/bin/env python3
"""What each column of a packed cell costs at each precision and compressor:
the measurement behind host pack's format 3 (host/src/compare/pack.rs).

Reads a run directory's metrics.jsonl (named as the argument) and prints,
per column, the compressed bytes of its values comma-separated, as
host pack writes a column (one stream each), under gzip -9 and bzip2 -9:
lengths and returns exactly (an f32's shortest decimal where the value is an
f32), success as 0/1, the update's episodes as steps, and each update
diagnostic rounded to 2 and 3 significant digits and to 3 and 4 decimal
places. Then format 3's choice (clip fractions and entropy to 3 decimals,
policy objective, value loss and approx_kl to 2 significant digits) summed,
under each compressor (xz -9e as well), beside format 2's (3 significant
digits, the entropy 4, no approx_kl, gzip), and xz's bytes over bzip2's for
each of format 3's columns. Config and summary texts (about 1.2 KB a cell)
are not counted.

Python parses metrics.jsonl exactly where the report's serde_json can land
a return one unit in the last place off (no f32 then), so the return
column can come out a little smaller here than in host pack.

    python3 scripts/pack_digits.py runs/paper-faithful/cells/ppo-n20-s0/metrics.jsonl
"""
import bz2
import json
import lzma
import struct
import sys
import zlib

DIAGNOSTICS = ["clip_fraction", "active_clip_fraction", "policy_objective", "value_loss", "approx_kl", "entropy"]
FORMAT_3 = {
    "clip_fraction": ("decimals", 3),
    "active_clip_fraction": ("decimals", 3),
    "policy_objective": ("significant", 2),
    "value_loss": ("significant", 2),
    "approx_kl": ("significant", 2),
    "entropy": ("decimals", 3),
}
FORMAT_2 = {
    "clip_fraction": ("significant", 3),
    "active_clip_fraction": ("significant", 3),
    "policy_objective": ("significant", 3),
    "value_loss": ("significant", 3),
    "entropy": ("significant", 4),
}
PRECISIONS = [("significant", 2), ("significant", 3), ("decimals", 3), ("decimals", 4)]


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
    text = f32_text(x) or repr(x)
    return text[:-2] if text.endswith(".0") else text


def rounded(x, precision):
    """x at a precision, written as its shortest decimal (as host pack does)."""
    if x is None:
        return ""
    kind, n = precision
    q = float(f"{x:.{n - 1}e}") if kind == "significant" else float(f"{x:.{n}f}")
    text = repr(q)
    return text[:-2] if text.endswith(".0") else text


def sizes(values):
    """gzip -9, bzip2 -9 and xz -9e bytes of the values written as a column."""
    data = ",".join(values).encode()
    xz = len(lzma.compress(data, preset=9 | lzma.PRESET_EXTREME))
    return len(zlib.compress(data, 9)), len(bz2.compress(data, 9)), xz


rows = [json.loads(line) for line in open(sys.argv[1]) if line.strip()]
eps = [r for r in rows if r.get("type") == "episode"]
ups = [r for r in rows if r.get("type") == "update"]
print(f"{len(eps)} episodes, {len(ups)} updates; bytes of each column alone, gzip -9 / bzip2 -9 (xz -9e)")
exact_sizes = {
    "length": sizes([exact(float(r["length"])) for r in eps]),
    "return": sizes([exact(float(r["return"])) for r in eps]),
    "success": sizes(["1" if r["success"] else "0" for r in eps]),
}
steps, before = [], 0
for r in ups:
    steps.append(str(r["episodes"] - before))
    before = r["episodes"]
exact_sizes["episodes"] = sizes(steps)
for name, (gz, bz, xz) in exact_sizes.items():
    print(f"{name:>22} {gz:>6} / {bz:<6} ({xz}) exact")
header = " ".join(f"{kind[:3]} {n}".rjust(15) for kind, n in PRECISIONS)
print(f"{'':>22} {header}")
table = {}
for name in DIAGNOSTICS:
    table[name] = {p: sizes([rounded(r.get(name), p) for r in ups]) for p in PRECISIONS}
    cells = " ".join(f"{gz:>7}/{bz:<7}" for gz, bz, _ in table[name].values())
    print(f"{name:>22} {cells}")
base = [sum(s[i] for s in exact_sizes.values()) for i in (0, 1, 2)]
for label, chosen in (("format 3", FORMAT_3), ("format 2", FORMAT_2)):
    total = [base[i] + sum(sizes([rounded(r.get(n), p) for r in ups])[i] for n, p in chosen.items()) for i in (0, 1, 2)]
    print(f"{label} columns: gzip {total[0]}, bzip2 {total[1]}, xz {total[2]}")
# xz against bzip2 for each of format 3's columns, the exact ones included.
ratios = {name: xz / bz for name, (_, bz, xz) in exact_sizes.items() if name != "episodes"}
ratios.update({n: sizes([rounded(r.get(n), p) for r in ups])[2] / table[n][p][1] for n, p in FORMAT_3.items()})
print("xz / bzip2 per format 3 column: " + ", ".join(f"{n} {x:.2f}" for n, x in ratios.items()))
