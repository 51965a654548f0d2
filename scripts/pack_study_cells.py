#!/usr/bin/env python3
"""Packs a study's finished cells that no earlier pack holds, for committing.

    python3 scripts/pack_study_cells.py runs/paper docs/results/paper

writes DEST/cells-<UTC date and time>.tar.gz with the study's current
study.json and, for each newly finished cell (summary.json says
"completed": true), its config.toml, metrics.jsonl and summary.json (no
checkpoints: a finished cell needs none). Unpack every pack in name order
into the study folder to resume it (`tar xzf PACK -C runs/paper`); the last
pack's study.json is the newest.
"""
import json
import sys
import tarfile
import time
from pathlib import Path

FILES = ("config.toml", "metrics.jsonl", "summary.json")


def packed_cells(dest: Path) -> set:
    cells = set()
    for pack in sorted(dest.glob("cells-*.tar.gz")):
        with tarfile.open(pack) as t:
            for name in t.getnames():
                parts = name.split("/")
                if len(parts) == 3 and parts[0] == "cells":
                    cells.add(parts[1])
    return cells


def finished(cell: Path) -> bool:
    try:
        return json.loads((cell / "summary.json").read_text()).get("completed") is True
    except (OSError, ValueError):
        return False


def main() -> int:
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    study, dest = Path(sys.argv[1]), Path(sys.argv[2])
    if not (study / "study.json").is_file():
        print(f"{study} holds no study.json: not a study folder", file=sys.stderr)
        return 2
    done = packed_cells(dest)
    new = sorted(
        c.name for c in (study / "cells").iterdir() if c.name not in done and finished(c)
    )
    if not new:
        print("no newly finished cells")
        return 0
    out = dest / time.strftime("cells-%Y-%m-%dT%H%M.tar.gz", time.gmtime())
    with tarfile.open(out, "w:gz") as t:
        t.add(study / "study.json", arcname="study.json")
        for name in new:
            for f in FILES:
                t.add(study / "cells" / name / f, arcname=f"cells/{name}/{f}")
    print(f"{out}: {len(new)} cells ({', '.join(new)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
