#!/usr/bin/env python3
"""The host crate's import graph: circles and arrows that point up.

Reads every `host/src/**/*.rs`, collects the paths each file names through
`crate::`, `super::` and `self::` (in `use` trees and inline), and `host::` in
main.rs, and draws one node per file at the level of the top rooms:
`compare::cli`, `train::rollout`, `vecenv`; a deeper file (compare/report/
view.rs) counts as its level-two parent (`compare::report`). Test-only code
(an item under `#[cfg(test)]`, a `mod tests;` file, a `tests.rs`) is left out:
tests may reach anywhere.

It prints

* circles: strongly connected components of more than one node, each with
  the arrows that close it, and
* upward arrows: a room importing from a room that LAYERS below puts above it
  (a lower room must not know a higher one).

`--check` exits 1 when either list is non-empty (with `--long N`, also when
a function is over N lines), so CI can hold the line; without it the script
only reports. `--long N` also lists functions longer
than N lines (default off), the other half of keeping rooms readable.

    python3 scripts/import_graph.py            # report
    python3 scripts/import_graph.py --check    # fail on circles/upward arrows
    python3 scripts/import_graph.py --check --long 100   # and on functions over 100 lines (CI)
    python3 scripts/import_graph.py --long 100 # plus functions over 100 lines

Why: a circle means two files can only be understood (and changed) together;
an upward arrow means a foundation depends on what is built on it. Both make
the next change harder than it needs to be.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from collections import defaultdict

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "host", "src")

# Rooms from the bottom up: a room may import only from rooms on its own
# level or below. Rooms not listed are unconstrained (leaf helpers such as
# clock, lock, splitmix sit at level 0).
LAYERS = [
    ["clock", "lock", "splitmix", "logging", "plotting"],
    ["vecenv", "rundir", "objective", "cleanup"],
    ["pool"],
    ["train"],
    ["compare", "bench"],
    ["main"],
]
LEVEL = {room: i for i, rooms in enumerate(LAYERS) for room in rooms}

IDENT = r"[A-Za-z_][A-Za-z0-9_]*"


def strip_comments_and_strings(text: str) -> str:
    """Blanks comments, string and char literals, keeping line breaks."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            i = j
        elif text.startswith("/*", i):
            depth, j = 1, i + 2
            while j < n and depth:
                if text.startswith("/*", j):
                    depth, j = depth + 1, j + 2
                elif text.startswith("*/", j):
                    depth, j = depth - 1, j + 2
                else:
                    j += 1
            out.append("\n" * text.count("\n", i, j))
            i = j
        elif c == "r" and re.match(r'r#*"', text[i:i + 10]) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            hashes = re.match(r'r(#*)"', text[i:]).group(1)
            end = text.find('"' + hashes, i + 2 + len(hashes))
            end = n if end < 0 else end + 1 + len(hashes)
            out.append('""' + "\n" * text.count("\n", i, end))
            i = end
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            out.append('""' + "\n" * text.count("\n", i, j))
            i = j + 1
        elif c == "'" and re.match(r"'(\\.[^']*|[^\\'])'", text[i:i + 12]):
            m = re.match(r"'(\\.[^']*|[^\\'])'", text[i:])
            out.append("' '")
            i += m.end()
        else:
            out.append(c)
            i += 1
    return "".join(out)


def skip_item(text: str, i: int) -> int:
    """End of the item starting at i: the `;` or the closing `}` at depth 0."""
    depth = 0
    n = len(text)
    while i < n:
        c = text[i]
        if c == "{":
            depth += 1
        elif c == "}":
            depth -= 1
            if depth == 0:
                return i + 1
        elif c == ";" and depth == 0:
            return i + 1
        i += 1
    return n


CFG_TEST = re.compile(r"#\[cfg\(test\)\]")
MOD_DECL = re.compile(r"\bmod\s+(" + IDENT + r")\s*;")


def drop_test_items(text: str) -> tuple[str, set[str]]:
    """Text without `#[cfg(test)]` items, and the names of test-only `mod x;`."""
    test_mods = set()
    out, i = [], 0
    for m in CFG_TEST.finditer(text):
        if m.start() < i:
            continue
        out.append(text[i:m.start()])
        end = skip_item(text, m.end())
        decl = MOD_DECL.search(text, m.end(), end)
        if decl and text[m.end():end].strip().startswith(("mod", "pub")):
            test_mods.add(decl.group(1))
        i = end
    out.append(text[i:])
    return "".join(out), test_mods


def expand_use_tree(tree: str) -> list[str]:
    """`a::{b, c::{d, e}}` -> ["a::b", "a::c::d", "a::c::e"]."""
    tree = re.sub(r"\s+", "", tree)

    def split_top(s: str) -> list[str]:
        parts, depth, cur = [], 0, []
        for ch in s:
            if ch == "{":
                depth += 1
            elif ch == "}":
                depth -= 1
            if ch == "," and depth == 0:
                parts.append("".join(cur))
                cur = []
            else:
                cur.append(ch)
        if cur:
            parts.append("".join(cur))
        return [p for p in parts if p]

    def expand(prefix: str, s: str) -> list[str]:
        brace = s.find("{")
        if brace < 0:
            path = re.sub(r"\bas\b.*$", "", s)
            return [prefix + path]
        head, body = s[:brace], s[brace + 1:s.rfind("}")]
        result = []
        for part in split_top(body):
            result.extend(expand(prefix + head, part))
        return result

    return expand("", tree)


USE = re.compile(r"\buse\s+([^;]+);")
INLINE = re.compile(r"(?<![A-Za-z0-9_:])((?:crate|super|self|host)(?:::" + IDENT + r")+)")


class Crate:
    def __init__(self, root: str):
        self.root = root
        self.files: dict[str, str] = {}  # module path ("compare::cli") -> file
        self.test_files: set[str] = set()
        self.paths: dict[str, list[str]] = {}
        self._walk()

    def _module_of(self, rel: str) -> str:
        parts = rel[:-3].split(os.sep)
        if parts[-1] in ("mod", "lib"):
            parts = parts[:-1]
        return "::".join(parts)

    def _walk(self) -> None:
        texts = {}
        for dirpath, _, names in os.walk(self.root):
            for name in sorted(names):
                if not name.endswith(".rs"):
                    continue
                full = os.path.join(dirpath, name)
                rel = os.path.relpath(full, self.root)
                module = "main" if rel == "main.rs" else self._module_of(rel)
                self.files[module] = rel
                with open(full, encoding="utf-8") as f:
                    texts[module] = f.read()
        for module, text in texts.items():
            clean, test_mods = drop_test_items(strip_comments_and_strings(text))
            for child in test_mods:
                self.test_files.add(f"{module}::{child}" if module else child)
            if module.split("::")[-1] == "tests":
                self.test_files.add(module)
            names = []
            for m in USE.finditer(clean):
                names.extend(expand_use_tree(m.group(1)))
            clean_no_use = USE.sub("", clean)
            names.extend(m.group(1) for m in INLINE.finditer(clean_no_use))
            self.paths[module] = names
        # children of test-only modules are test-only too
        for module in list(self.files):
            if any(module == t or module.startswith(t + "::") for t in self.test_files):
                self.test_files.add(module)

    def resolve(self, module: str, path: str) -> str | None:
        """The module a path points into, as a crate-absolute module path."""
        parts = path.split("::")
        is_main = module == "main"
        if parts[0] in ("crate",) or (parts[0] == "host" and is_main):
            base, rest = [], parts[1:]
        elif parts[0] in ("super", "self"):
            base = module.split("::") if module else []
            # a file module's `self` is itself; a mod.rs's too
            rest = parts
            while rest and rest[0] in ("super", "self"):
                if rest[0] == "super":
                    base = base[:-1]
                rest = rest[1:]
        else:
            return None
        if is_main and parts[0] != "host":
            return None
        # longest prefix that is a module file
        target = base
        for part in rest:
            candidate = "::".join(target + [part])
            if candidate in self.files:
                target = target + [part]
            else:
                break
        return "::".join(target)


def node_of(module: str) -> str:
    """compare::report::view -> compare::report; vecenv -> vecenv; "" -> lib."""
    if not module:
        return "lib"
    return "::".join(module.split("::")[:2])


def room_of(node: str) -> str:
    return node.split("::")[0]


def build_graph(crate: Crate) -> dict[str, dict[str, set[str]]]:
    """node -> {imported node -> {example paths}}."""
    edges: dict[str, dict[str, set[str]]] = defaultdict(lambda: defaultdict(set))
    for module, paths in crate.paths.items():
        if module in crate.test_files:
            continue
        src = node_of(module)
        for path in paths:
            target = crate.resolve(module, path)
            if target is None:
                continue
            dst = node_of(target)
            if dst == src or dst == "lib":
                continue
            edges[src][dst].add(path)
        edges.setdefault(src, defaultdict(set))
    return edges


def strongly_connected(edges: dict[str, dict[str, set[str]]]) -> list[list[str]]:
    """Tarjan's algorithm, iterative."""
    index, low, on_stack, stack, result = {}, {}, set(), [], []
    counter = [0]
    nodes = sorted(set(edges) | {d for e in edges.values() for d in e})
    for start in nodes:
        if start in index:
            continue
        work = [(start, iter(sorted(edges.get(start, {}))))]
        index[start] = low[start] = counter[0]
        counter[0] += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, it = work[-1]
            advanced = False
            for nxt in it:
                if nxt not in index:
                    index[nxt] = low[nxt] = counter[0]
                    counter[0] += 1
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(sorted(edges.get(nxt, {})))))
                    advanced = True
                    break
                if nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == node:
                        break
                if len(comp) > 1:
                    result.append(sorted(comp))
    return sorted(result)


FN_START = re.compile(r"^(\s*)(?:pub(?:\([^)]*\))?\s+)?(?:const\s+)?(?:async\s+)?(?:unsafe\s+)?(?:extern\s+\"[^\"]*\"\s+)?fn\s+(" + IDENT + r")")


def long_functions(root: str, limit: int) -> list[tuple[int, str, int, str]]:
    """(lines, file, first line, name) of non-test functions over `limit` lines."""
    found = []
    for dirpath, _, names in os.walk(root):
        for name in sorted(names):
            if not name.endswith(".rs") or name == "tests.rs":
                continue
            full = os.path.join(dirpath, name)
            rel = os.path.relpath(full, os.path.join(root, "..", ".."))
            with open(full, encoding="utf-8") as f:
                text = f.read()
            clean, _ = drop_test_items(strip_comments_and_strings(text))
            lines = clean.split("\n")
            offsets = [0]
            for line in lines:
                offsets.append(offsets[-1] + len(line) + 1)
            for lineno, line in enumerate(lines):
                m = FN_START.match(line)
                if not m:
                    continue
                start = offsets[lineno]
                end = skip_item(clean, start)
                if clean[start:end].rstrip().endswith(";"):
                    continue  # a declaration without a body
                length = clean.count("\n", start, end) + 1
                if length > limit:
                    found.append((length, rel, lineno + 1, m.group(2)))
    return sorted(found, reverse=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--check", action="store_true", help="exit 1 on any circle or upward arrow (and, with --long, long function)"
    )
    parser.add_argument("--long", type=int, metavar="N", help="also list functions over N lines")
    parser.add_argument("--root", default=ROOT, help="the crate's src folder (default host/src)")
    args = parser.parse_args()

    crate = Crate(os.path.normpath(args.root))
    edges = build_graph(crate)

    circles = strongly_connected(edges)
    print(f"circles: {len(circles)}")
    for comp in circles:
        members = set(comp)
        print("  " + " <-> ".join(comp))
        for src in comp:
            for dst in sorted(edges[src]):
                if dst in members:
                    example = sorted(edges[src][dst])[0]
                    print(f"      {src} -> {dst}  ({example})")

    upward = []
    for src in sorted(edges):
        for dst in sorted(edges[src]):
            a, b = room_of(src), room_of(dst)
            if a != b and a in LEVEL and b in LEVEL and LEVEL[b] > LEVEL[a]:
                upward.append((src, dst, sorted(edges[src][dst])[0]))
    print(f"upward arrows: {len(upward)}")
    for src, dst, example in upward:
        print(f"  {src} -> {dst}  ({example})")

    longs = []
    if args.long is not None:
        longs = long_functions(crate.root, args.long)
        print(f"functions over {args.long} lines: {len(longs)}")
        for length, rel, line, name in longs:
            print(f"  {length:4d}  {rel}:{line}  {name}")

    if args.check and (circles or upward or longs):
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
