"""Env steps per second through Python: cliplab_pistonball against the real
PettingZoo pistonball_v6, side by side in one run, on one core.

    PY=$(scripts/python-venv.sh)
    $PY python/benches/bench.py                 # n = 20, 5 alternating rounds of 2 s each
    $PY python/benches/bench.py --json out.json
    $PY python/benches/bench.py --only "cliplab parallel_env pixels"   # pixels, pixels64, SuperSuit

Every variant runs the same loop as the reference's own measurements: a
parallel_env, uniformly random discrete actions drawn with numpy, a reset
when the episode ends (counted in the time). The reference runs with
render_mode="rgb_array" so that its observations are real (with None it
never paints the ball). The batched VectorPistonball is measured beside
`env-pistonball bench` (the same game in Rust, no Python) on the same
configuration: vector observations, `--envs` environments per batch. The
PettingZoo CleanRL tutorial's SuperSuit chain (grey, 64 x 64, a stack of 4)
on the pixels is measured beside obs_mode="pixels64", which computes the same
stacks in Rust.

The variants are measured in turns, round after round, and each figure is the
median over rounds, so a load that comes and goes hits them alike. The
process (and env-pistonball, which inherits it) is pinned to one CPU.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
import warnings
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
warnings.filterwarnings("ignore")

import numpy as np  # noqa: E402

import cliplab_pistonball as cp  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def game_kwargs(n):
    # The paper's settings, which `env-pistonball bench` uses (its default preset).
    return dict(n_pistons=n, continuous=False, random_drop=False, max_cycles=125)


def parallel_rate(make, seconds, warmup=20, seed=0):
    """Env steps/s of one parallel_env through the reference's loop."""
    env = make()
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    agents = env.possible_agents

    def one():
        draws = rng.integers(0, 3, size=len(agents))
        actions = {a: int(x) for a, x in zip(agents, draws)}
        _, _, terminations, truncations, _ = env.step(actions)
        if any(terminations.values()) or any(truncations.values()):
            env.reset()

    for _ in range(warmup):
        one()
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for _ in range(10):
            one()
        steps += 10
    rate = steps / (time.perf_counter() - start)
    env.close()
    return rate


def vector_rate(n, num_envs, seconds, obs_mode="vector", seed=0):
    """Env steps/s of VectorPistonball (num_envs env steps per call)."""
    vec = cp.VectorPistonball(num_envs=num_envs, obs_mode=obs_mode, **game_kwargs(n))
    rng = np.random.default_rng(seed)
    vec.reset(seed=seed)
    shape = (num_envs, n)
    for _ in range(20):
        vec.step(rng.integers(0, 3, size=shape))
    calls, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for _ in range(10):
            vec.step(rng.integers(0, 3, size=shape))
        calls += 10
    return calls * num_envs / (time.perf_counter() - start)


def tutorial_chain(env):
    """The CleanRL tutorial's preprocessing: the paper's 64 x 64 x 4 grey stacks."""
    import supersuit as ss

    env = ss.color_reduction_v0(env)
    env = ss.resize_v1(env, 64, 64)
    return ss.frame_stack_v1(env, 4)


def rust_rate(binary, n, num_envs, seconds, mode="vector"):
    """`env-pistonball bench`'s figure for one mode (one measurement)."""
    out = subprocess.run(
        [str(binary), "bench", "--modes", mode, "--pistons", str(n), "--envs", str(num_envs),
         "--seconds", str(seconds), "--repeats", "1", "--json"],
        check=True, capture_output=True, text=True,
    )
    return json.loads(out.stdout)["results"][0]["env_steps_per_s"]


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=int, default=20)
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--seconds", type=float, default=2.0, help="per variant and round")
    p.add_argument("--envs", type=int, default=4, help="environments per VectorPistonball / bench batch")
    p.add_argument("--binary", default=ROOT / "target/release/env-pistonball")
    p.add_argument("--cpu", type=int, default=None, help="CPU to pin to (default: the first allowed)")
    p.add_argument("--no-reference", action="store_true", help="skip the PettingZoo reference")
    p.add_argument("--only", help="measure only the variants whose name contains this text")
    p.add_argument("--json", help="also write the figures here")
    args = p.parse_args()

    cpu = args.cpu if args.cpu is not None else min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpu})
    n = args.n
    variants = {}
    if not args.no_reference:
        from pettingzoo.butterfly import pistonball_v6

        variants["reference parallel_env pixels (rgb_array)"] = lambda s: parallel_rate(
            lambda: pistonball_v6.parallel_env(render_mode="rgb_array", **game_kwargs(n)), s
        )
    for mode in cp.OBS_MODES:
        variants[f"cliplab parallel_env {mode}"] = lambda s, mode=mode: parallel_rate(
            lambda: cp.parallel_env(obs_mode=mode, **game_kwargs(n)), s
        )
    variants["cliplab parallel_env pixels + SuperSuit chain"] = lambda s: parallel_rate(
        lambda: tutorial_chain(cp.parallel_env(**game_kwargs(n))), s
    )
    variants[f"cliplab VectorPistonball vector x{args.envs}"] = lambda s: vector_rate(n, args.envs, s)
    variants[f"env-pistonball bench vector x{args.envs} (Rust)"] = lambda s: rust_rate(
        args.binary, n, args.envs, s
    )
    variants[f"cliplab VectorPistonball pixels x{args.envs}"] = lambda s: vector_rate(
        n, args.envs, s, obs_mode="pixels"
    )
    variants[f"env-pistonball bench pixels x{args.envs} (Rust)"] = lambda s: rust_rate(
        args.binary, n, args.envs, s, mode="pixels"
    )
    if args.only:
        variants = {name: m for name, m in variants.items() if args.only in name}
        if not variants:
            p.error(f"no variant's name contains {args.only!r}")

    samples = {name: [] for name in variants}
    for r in range(args.rounds):
        for name, measure in variants.items():
            samples[name].append(measure(args.seconds))
        print(f"round {r + 1}/{args.rounds} done", file=sys.stderr, flush=True)

    medians = {name: statistics.median(v) for name, v in samples.items()}
    print(f"n_pistons={n}, discrete random actions, CPU {cpu}, {args.rounds} rounds of {args.seconds} s "
          "(median env steps/s; samples in round order)")
    for name, v in samples.items():
        print(f"  {name:48s} {medians[name]:10.1f}   {[round(x, 1) for x in v]}")

    def ratio(a, b):
        # Per round, then the median: the two were measured seconds apart.
        return statistics.median(x / y for x, y in zip(samples[a], samples[b]))

    pairs = [(f"cliplab parallel_env {mode}", "reference parallel_env pixels (rgb_array)")
             for mode in cp.OBS_MODES]
    pairs += [(f"cliplab VectorPistonball {mode} x{args.envs}", f"env-pistonball bench {mode} x{args.envs} (Rust)")
              for mode in ("vector", "pixels")]
    pairs.append(("cliplab parallel_env pixels64", "cliplab parallel_env pixels + SuperSuit chain"))
    ratios = {f"{a} / {b}": ratio(a, b) for a, b in pairs if a in samples and b in samples}
    for name, value in ratios.items():
        print(f"  {name:80s} {value:7.3f}")
    if args.json:
        Path(args.json).write_text(json.dumps(dict(n_pistons=n, cpu=cpu, samples=samples,
                                                   medians=medians, ratios=ratios), indent=1))


if __name__ == "__main__":
    main()
