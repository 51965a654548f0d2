#!/usr/bin/env python3
"""Packs a study's finished cells that no earlier pack holds, for committing.

    python3 scripts/pack_study_cells.py runs/paper docs/results/paper
    python3 scripts/pack_study_cells.py --unfinished runs/paper docs/results/paper

writes DEST/cells-<UTC date and time>.tar.gz with the study's current
study.json and, for each newly finished cell (summary.json says
"completed": true), its config.toml, metrics.jsonl and summary.json, and
an MP-MAPPO cell's mp.jsonl (which path collected each batch, and the
scores that picked it), but no checkpoints: a finished cell needs none. Unpack every pack in name order
into the study folder to resume it (`tar xzf PACK -C runs/paper`); the last
pack's study.json is the newest.

With --unfinished it writes DEST/unfinished.tar.gz instead (replacing the
one there): each cell that has a checkpoint but is not finished, with what
resuming it needs (its top-level files, checkpoints/latest, the checkpoint
that names and checkpoints/actions.bin), so a study stopped mid-cell
resumes on another machine from where it stopped rather than from the
cell's start. Unpack it after the cells-*.tar.gz packs.

Because unfinished.tar.gz is unpacked last, it must never hold a cell that a
cells pack holds finished, nor a study.json older than theirs: each new
cells pack therefore also rewrites unfinished.tar.gz without the cells it
packs and with the current study.json (and removes it once it holds no
cell).
"""
import json
import sys
import tarfile
import time
from pathlib import Path

FILES = ("config.toml", "metrics.jsonl", "summary.json")
# Packed where the cell has it (MP-MAPPO runs only).
OPTIONAL_FILES = ("mp.jsonl",)


def cell_of(member: str):
    """The cell a pack member belongs to ("cells/<cell>/..."), or None (study.json)."""
    parts = member.split("/")
    return parts[1] if len(parts) >= 3 and parts[0] == "cells" else None


def packed_cells(dest: Path) -> set:
    cells = set()
    for pack in sorted(dest.glob("cells-*.tar.gz")):
        with tarfile.open(pack) as t:
            cells.update(cell_of(name) for name in t.getnames())
    return cells - {None}


def finished(cell: Path) -> bool:
    try:
        return json.loads((cell / "summary.json").read_text()).get("completed") is True
    except (OSError, ValueError):
        return False


def resume_files(cell: Path) -> list:
    """What resuming an unfinished cell needs, or [] for a cell without a checkpoint."""
    ckpts = cell / "checkpoints"
    try:
        latest = ckpts / (ckpts / "latest").read_text().strip()
    except OSError:
        return []
    if not latest.is_dir():
        return []
    files = [
        f
        for f in cell.iterdir()
        if f.is_file() and not f.name.startswith(".") and f.suffix not in (".png", ".svg")
    ]
    files += [ckpts / "latest", ckpts / "actions.bin"]
    files += [f for f in latest.iterdir() if f.is_file()]
    return files


def pack_unfinished(study: Path, dest: Path) -> int:
    cells = sorted(
        c for c in (study / "cells").iterdir() if c.is_dir() and not finished(c) and resume_files(c)
    )
    out = dest / "unfinished.tar.gz"
    if not cells:
        out.unlink(missing_ok=True)
        print("no unfinished cells with a checkpoint")
        return 0
    tmp = out.with_suffix(".tmp")
    with tarfile.open(tmp, "w:gz") as t:
        t.add(study / "study.json", arcname="study.json")
        for cell in cells:
            for f in resume_files(cell):
                t.add(f, arcname=str(f.relative_to(study)))
    tmp.replace(out)
    print(f"{out}: {len(cells)} unfinished cells ({', '.join(c.name for c in cells)})")
    return 0


def new_pack_name(dest: Path) -> Path:
    """cells-<UTC minute>.tar.gz, waiting for the next minute if this one's exists.

    A name must never be reused (that would overwrite a pack) and must sort
    after every earlier pack's in any locale's collation (`ls | sort` in
    the restore recipe), which names of one fixed shape do.
    """
    while True:
        out = dest / time.strftime("cells-%Y-%m-%dT%H%M.tar.gz", time.gmtime())
        if not out.exists():
            return out
        time.sleep(1)


def prune_unfinished(study: Path, dest: Path, finished_cells: set) -> None:
    """Drops `finished_cells` from unfinished.tar.gz and gives it the current study.json."""
    out = dest / "unfinished.tar.gz"
    if not out.is_file():
        return
    tmp = out.with_suffix(".tmp")
    with tarfile.open(out) as old:
        members = old.getmembers()
        held = {cell_of(m.name) for m in members} - {None}
        if not held & finished_cells:
            return
        kept = held - finished_cells
        if kept:
            with tarfile.open(tmp, "w:gz") as new:
                new.add(study / "study.json", arcname="study.json")
                for m in members:
                    if cell_of(m.name) in kept:
                        new.addfile(m, old.extractfile(m) if m.isfile() else None)
    if kept:
        tmp.replace(out)
        print(f"{out}: now {len(kept)} unfinished cells ({', '.join(sorted(kept))})")
    else:
        out.unlink()
        print(f"{out}: removed, every cell it held is finished")


def main() -> int:
    args = sys.argv[1:]
    unfinished = args[:1] == ["--unfinished"]
    if unfinished:
        args = args[1:]
    if len(args) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    study, dest = Path(args[0]), Path(args[1])
    if not (study / "study.json").is_file():
        print(f"{study} holds no study.json: not a study folder", file=sys.stderr)
        return 2
    if unfinished:
        return pack_unfinished(study, dest)
    done = packed_cells(dest)
    new = sorted(
        c.name for c in (study / "cells").iterdir() if c.name not in done and finished(c)
    )
    if not new:
        print("no newly finished cells")
        prune_unfinished(study, dest, done)
        return 0
    out = new_pack_name(dest)
    with tarfile.open(out, "w:gz") as t:
        t.add(study / "study.json", arcname="study.json")
        for name in new:
            cell = study / "cells" / name
            present = [f for f in OPTIONAL_FILES if (cell / f).is_file()]
            for f in (*FILES, *present):
                t.add(cell / f, arcname=f"cells/{name}/{f}")
    print(f"{out}: {len(new)} cells ({', '.join(new)})")
    prune_unfinished(study, dest, done | set(new))
    return 0


if __name__ == "__main__":
    sys.exit(main())
