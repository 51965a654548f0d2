#!/usr/bin/env python3
"""Wall time of every test binary of the workspace and of each test in it.

    python3 scripts/test_times.py [--out FILE.md]

Builds the test binaries the README's test command builds (`cargo test
--workspace --release --locked --no-run`), then runs each one in its
package's folder (as `cargo test` does), one binary at a time, its tests in
parallel as usual. Per-test times come from libtest's own `--report-time`
(an unstable flag: RUSTC_BOOTSTRAP=1 is set for the test binaries only, so
nothing is compiled differently). Doc-tests are not included. Prints a
Markdown table per binary (slowest first) and the five slowest tests.
"""

import argparse
import json
import os
import re
import subprocess
import sys
import time

TEST_LINE = re.compile(r"^test (\S+) \.\.\. (\w+) <([0-9.]+)s>")


def test_binaries():
    out = subprocess.run(
        ["cargo", "test", "--workspace", "--release", "--locked", "--no-run",
         "--message-format=json"],
        check=True, capture_output=True, text=True).stdout
    found = []
    for line in out.splitlines():
        msg = json.loads(line)
        if msg.get("reason") == "compiler-artifact" and msg["profile"]["test"] \
                and msg.get("executable"):
            name = msg["target"]["name"]
            kind = msg["target"]["kind"][0]
            label = f"{msg['package_id'].split('#')[0].rsplit('/', 1)[-1]} {kind} {name}"
            found.append((label, msg["executable"], os.path.dirname(msg["manifest_path"])))
    return found


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", help="also write the tables to this file")
    args = ap.parse_args()
    env = dict(os.environ, RUSTC_BOOTSTRAP="1")
    rows, tests, failed = [], [], []
    for label, exe, cwd in test_binaries():
        start = time.monotonic()
        # Examples run by the tests have no libtest harness (no flags).
        flags = [] if " example " in label else ["-Z", "unstable-options", "--report-time"]
        run = subprocess.run([exe] + flags,
                             cwd=cwd, env=env, capture_output=True, text=True)
        wall = time.monotonic() - start
        n = 0
        for line in run.stdout.splitlines():
            m = TEST_LINE.match(line)
            if m:
                n += 1
                tests.append((float(m.group(3)), label, m.group(1), m.group(2)))
        if run.returncode != 0:
            failed.append(label)
        rows.append((wall, label, n, run.returncode))
        print(f"{wall:8.1f} s  {n:3d} tests  rc {run.returncode}  {label}", file=sys.stderr)
    rows.sort(reverse=True)
    tests.sort(reverse=True)
    lines = ["| test binary | tests | wall s | exit |", "|---|---:|---:|---:|"]
    lines += [f"| {label} | {n} | {wall:.1f} | {rc} |" for wall, label, n, rc in rows]
    lines += [f"| **all {len(rows)} binaries** | {sum(r[2] for r in rows)} | "
              f"{sum(r[0] for r in rows):.1f} | |", "",
              "| slowest tests | binary | s |", "|---|---|---:|"]
    lines += [f"| {name} ({res}) | {label} | {secs:.1f} |"
              for secs, label, name, res in tests[:5]]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text)
    if failed:
        print("failed: " + ", ".join(failed), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
