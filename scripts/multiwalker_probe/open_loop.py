"""Open-loop comparison of the rapier2d port with the real multiwalker_v9
(issue #32, item 3): the same seed's reset on both sides, then the same
action sequence on both, and how many steps every walker's hull stays within
a fraction (default 1%) of the terrain length of the reference's hull.

The terrain length is the reference's TERRAIN_LENGTH * TERRAIN_STEP
(200 * 14/30 = 93.33 m; the terrain's last vertex is one step short of it,
at 92.87 m), so 1% is 0.933 m. The error at a step is the largest Euclidean
distance, over the walkers present on both sides, between a walker's hull
origin (Box2D's body position) on the two sides.

Policies (seeds 0..SEEDS-1, max_cycles 500, the default arguments otherwise):
  random  i.i.d. uniform [-1, 1]^4 per walker and step, float32, from
          np.random.default_rng(seed): 500 rows written to a file
  zero    500 rows of zeros
  gait    the reference runs gait.py (as env_multiwalker/src/gait.rs) on its
          own observations; the actions it took are recorded and replayed on
          the port, so the port gets the reference's actions, open loop
  gait-own (with --gait-own) each side runs the gait on its own
          observations: not the same actions, a closed-loop comparison
The port runs `env-multiwalker trace --seed S --actions FILE --json` (or
`--gait --steps 500 --json`). Each side's episode ends at its own step; the
comparison counts up to the first end on either side (the ending step
included, with the fallen walker, removed there, left out).

With --from-step K the port starts from the reference's body states after
K steps (`trace --from-state`, as dump_state.py) and both run the rest of the
actions: what the solvers' difference alone does, without the start-up.

"steps within" is the number of steps 1, 2, ... before the first step whose
error exceeds the threshold; a value marked + never exceeded it and is the
number of steps compared (a lower bound).

    /tmp/mwvenv9/bin/python scripts/multiwalker_probe/open_loop.py [--seeds 20]
        [--policies random,zero,gait] [--gait-own] [--from-step K] [--bin PATH] [--curves FILE]
"""
import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

warnings.filterwarnings("ignore")
import numpy as np
from pettingzoo.sisl import multiwalker_v9 as mw
from pettingzoo.sisl.multiwalker.multiwalker_base import TERRAIN_LENGTH, TERRAIN_STEP

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import gait  # noqa: E402
from port_binary import default_bin  # noqa: E402

TERRAIN_M = TERRAIN_LENGTH * TERRAIN_STEP
CURVE_STEPS = [0, 1, 2, 3, 5, 10, 20, 30, 50, 100, 200, 300, 500]


def body_states(b):
    """Every body's x y angle vx vy w, as dump_state.py writes them for
    `env-multiwalker trace --from-state`."""
    lines = []
    for w in b.walkers:
        for bd in [w.hull] + list(w.legs):
            lines.append(f"{bd.position.x!r} {bd.position.y!r} {bd.angle!r} {bd.linearVelocity.x!r} "
                         f"{bd.linearVelocity.y!r} {bd.angularVelocity!r}")
    p = b.package
    lines.append(f"{p.position.x!r} {p.position.y!r} {p.angle!r} {p.linearVelocity.x!r} "
                 f"{p.linearVelocity.y!r} {p.angularVelocity!r}")
    return "\n".join(lines) + "\n"


def reference(seed, policy, max_cycles, rows=None, state_at=None):
    """Runs the real env from reset(seed=seed). Returns (hulls, actions,
    ended_at, state): hulls[t] lists each walker's (x, y) or None after t
    steps; actions[t] the n*4 floats of step t + 1; ended_at the ending step
    or None if the rows ran out first; state every body's state after
    state_at steps (None if not asked or not reached)."""
    env = mw.parallel_env(max_cycles=max_cycles)
    obs, _ = env.reset(seed=seed)
    b = env.unwrapped.env
    n = b.n_walkers

    def read():
        return [None if w.hull is None else (w.hull.position.x, w.hull.position.y) for w in b.walkers]

    hulls, actions, state = [read()], [], None
    for t in range(max_cycles if rows is None else len(rows)):
        if policy == "gait":
            act = np.stack([gait.action(obs[f"walker_{i}"], t) for i in range(n)])
        else:
            act = rows[t].reshape(n, 4)
        obs, *_ = env.step({f"walker_{i}": act[i] for i in range(n)})
        actions.append(act.reshape(-1))
        hulls.append(read())
        if not env.agents:
            return hulls, actions, t + 1, state
        if state_at == t + 1:
            state = body_states(b)
    return hulls, actions, None, state


def port(binary, seed, args):
    out = subprocess.run([binary, "trace", "--seed", str(seed), "--json", *args], capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"{binary} trace --seed {seed} {' '.join(args)} failed:\n{out.stderr}")
    j = json.loads(out.stdout)
    return [[None if h is None else tuple(h) for h in step] for step in j["hulls"]], j["ended_at"]


def write_rows(path, rows):
    # repr of a float32 as a Python float is the shortest string that reads
    # back as that float32, so the port gets the same actions bit for bit.
    with open(path, "w") as f:
        f.write("# one step per line: walker 0's hip, knee, hip, knee, then walker 1's, ...\n")
        for r in rows:
            f.write(" ".join(repr(float(v)) for v in np.asarray(r, np.float32)) + "\n")


def errors(ref, prt):
    """Per-step max hull distance over the walkers present on both sides,
    up to the shorter of the two records."""
    out = []
    for a, b in zip(ref, prt):
        d = [math.hypot(p[0] - q[0], p[1] - q[1]) for p, q in zip(a, b) if p is not None and q is not None]
        out.append(max(d) if d else float("nan"))
    return out


def steps_within(err, threshold):
    """(steps before the first exceedance, censored?)"""
    for t, e in enumerate(err):
        if t > 0 and e > threshold:
            return t - 1, False
    return len(err) - 1, True


def fmt_within(v):
    return f"{v[0]}+" if v[1] else str(v[0])


def end_str(e, rows):
    return str(e) if e is not None else f">{rows}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--policies", default="random,zero,gait")
    ap.add_argument("--gait-own", action="store_true", help="also the closed-loop gait row")
    ap.add_argument("--max-cycles", type=int, default=500)
    ap.add_argument("--fraction", type=float, default=0.01)
    ap.add_argument("--bin", default=default_bin())
    ap.add_argument("--from-step", type=int, default=0,
                    help="start the port from the reference's body states after this many steps "
                         "(trace --from-state), with the rest of the actions; steps count from there")
    ap.add_argument("--curves", help="write every per-step error curve to this JSON file")
    a = ap.parse_args()
    if not os.access(a.bin, os.X_OK):
        sys.exit(f"no port binary at {a.bin}: build it with cargo build --release -p env_multiwalker (or pass --bin)")
    if a.from_step and a.gait_own:
        sys.exit("--gait-own starts from the reset only: the port's gait would read the reset's observations")
    thr = a.fraction * TERRAIN_M
    tight = thr / 10
    policies = a.policies.split(",") + (["gait-own"] if a.gait_own else [])
    if a.from_step:
        print(f"the port starts from the reference's state after step {a.from_step}; step 0 below is that state")
    print(f"terrain length TERRAIN_LENGTH * TERRAIN_STEP = {TERRAIN_M:.4f} m; "
          f"threshold {a.fraction:g} of it = {thr:.4f} m (and a tenth of that, {tight:.4f} m)\n")
    curves, summary = {}, []
    with tempfile.TemporaryDirectory() as tmp:
        for policy in policies:
            print(f"## {policy}\n")
            print("| seed | reference ends | port ends | steps compared | within 1% | within 0.1% | error at step 10 (m) | error at the last compared step (m) |")
            print("|---|---|---|---|---|---|---|---|")
            rows_w, rows_t, curves[policy] = [], [], {}
            for seed in range(a.seeds):
                n = 3
                k = a.from_step
                if policy == "gait-own":
                    ref, _, ref_end, _ = reference(seed, "gait", a.max_cycles)
                    prt, prt_end = port(a.bin, seed, ["--gait", "--steps", str(a.max_cycles)])
                    n_rows = a.max_cycles
                else:
                    if policy == "random":
                        rows = np.random.default_rng(seed).uniform(-1, 1, (a.max_cycles, n * 4)).astype(np.float32)
                    elif policy == "zero":
                        rows = np.zeros((a.max_cycles, n * 4), np.float32)
                    elif policy == "gait":
                        rows = None  # the reference's own gait, recorded
                    else:
                        sys.exit(f"unknown policy {policy!r}: random, zero, gait, gait-own")
                    ref, acts, ref_end, state = reference(seed, policy, a.max_cycles, rows, state_at=k or None)
                    rows = acts if rows is None else rows
                    args = []
                    if k:
                        if state is None:
                            print(f"| {seed} | {ref_end} | - | 0 | - | - | - | - |")
                            continue
                        state_path = os.path.join(tmp, f"{policy}-{seed}.state")
                        with open(state_path, "w") as f:
                            f.write(state)
                        args = ["--from-state", state_path]
                        ref = ref[k:]
                        ref_end = None if ref_end is None else ref_end - k
                        rows = rows[k:]
                    path = os.path.join(tmp, f"{policy}-{seed}.txt")
                    write_rows(path, rows)
                    prt, prt_end = port(a.bin, seed, ["--actions", path, *args])
                    n_rows = len(rows)
                err = errors(ref, prt)
                w, wt = steps_within(err, thr), steps_within(err, tight)
                rows_w.append(w)
                rows_t.append(wt)
                curves[policy][seed] = err
                e10 = f"{err[10]:.4f}" if len(err) > 10 else "-"
                print(f"| {seed} | {end_str(ref_end, n_rows)} | {end_str(prt_end, n_rows)} | {len(err) - 1} | "
                      f"{fmt_within(w)} | {fmt_within(wt)} | {e10} | {err[-1]:.4f} |")
            med = statistics.median(v for v, _ in rows_w)
            med_t = statistics.median(v for v, _ in rows_t)
            cens = sum(c for _, c in rows_w)
            summary.append((policy, len(rows_w), med, cens, med_t, sum(c for _, c in rows_t),
                            min(v for v, _ in rows_w), max(v for v, _ in rows_w)))
            print()
    print("## Summary\n")
    print("| policy | seeds | steps within 1%: median [min, max] | of them never exceeded (+) | within 0.1%: median | never exceeded |")
    print("|---|---|---|---|---|---|")
    for p, k, m, c, mt, ct, lo, hi in summary:
        print(f"| {p} | {k} | {m:g} [{lo}, {hi}] | {c} | {mt:g} | {ct} |")
    print("\n## Median over seeds of the per-step max hull error (m), seeds still compared at that step\n")
    print("| step | " + " | ".join(policies) + " |")
    print("|---|" + "---|" * len(policies))
    for t in CURVE_STEPS:
        cells = []
        for p in policies:
            v = [c[t] for c in curves[p].values() if len(c) > t and not math.isnan(c[t])]
            cells.append(f"{statistics.median(v):.4f} (n={len(v)})" if v else "-")
        print(f"| {t} | " + " | ".join(cells) + " |")
    if a.curves:
        with open(a.curves, "w") as f:
            json.dump({"terrain_m": TERRAIN_M, "threshold_m": thr, "curves": curves}, f)


if __name__ == "__main__":
    main()
