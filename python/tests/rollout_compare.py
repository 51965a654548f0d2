"""Episode statistics of a policy through the Python package against
`env-pistonball rollout` on the same configuration.

The heuristic is deterministic, so through Python it plays exactly the
episodes `rollout` plays (same seed, same stream): the statistics agree to
the last bit. The random policy draws its actions from numpy here and from
its own PCG stream there, so the two agree within their confidence intervals.

    PY=$(scripts/python-venv.sh)
    $PY python/tests/rollout_compare.py --episodes 1000 --preset reference
    $PY python/tests/rollout_compare.py --episodes 1000 --preset paper
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

import cliplab_pistonball as cp

Z95 = 1.959963984540054


def rollout(binary, policy, episodes, seed, preset):
    """`env-pistonball rollout --json`'s report."""
    out = subprocess.run(
        [str(binary), "rollout", "--policy", policy, "--episodes", str(episodes),
         "--seed", str(seed), "--preset", preset, "--json"],
        check=True, capture_output=True, text=True,
    )
    return json.loads(out.stdout)


def env_for(config):
    """A parallel_env on `rollout`'s configuration (its JSON `config`)."""
    if config["local_ratio"] != 0:
        raise ValueError("local_ratio is not a pistonball_v6 argument: compare at 0")
    kwargs = {k: v for k, v in config.items() if k not in ("local_ratio", "obs_mode")}
    # The observation mode does not change the game; vector is the cheapest.
    return cp.parallel_env(obs_mode="vector", **kwargs)


def heuristic(env, _rng):
    """env_pistonball's `heuristic`: piston i (centre 60 + 40 i) moves down if
    its centre is left of the ball's centre, else up."""
    bx = env.ball.position[0]
    if env.continuous:
        down, up = np.array([-1.0], np.float32), np.array([1.0], np.float32)
    else:
        down, up = 0, 2
    return {a: down if 60 + 40 * i < bx else up for i, a in enumerate(env.agents)}


def random_policy(env, rng):
    if env.continuous:
        draws = rng.uniform(-1, 1, (len(env.agents), 1)).astype(np.float32)
    else:
        draws = rng.integers(0, 3, len(env.agents))
    return dict(zip(env.agents, draws))


POLICIES = {"heuristic": heuristic, "random": random_policy}


def play(env, policy, episodes, seed):
    """(length, return as the mean over agents, success) per episode, summed as
    `env_pistonball::rollout::run` sums them (per agent in f64, then the mean)."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(episodes):
        env.reset(seed=seed if k == 0 else None)
        returns = [0.0] * env.n_pistons
        while env.agents:
            _, rewards, terminations, _, _ = env.step(policy(env, rng))
            for i, agent in enumerate(env.possible_agents):
                returns[i] += rewards[agent]
        out.append((env.frames, sum(returns) / env.n_pistons, terminations["piston_0"]))
    return out


def summary(episodes):
    """The fields of `rollout --json` that a comparison needs, computed the same way."""
    n = len(episodes)

    def stats(values):
        mean = sum(values) / n
        std = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1)) if n > 1 else 0.0
        half = Z95 * std / math.sqrt(n)
        return mean, std, [mean - half, mean + half]

    length_mean, length_std, length_ci = stats([float(e[0]) for e in episodes])
    return_mean, return_std, return_ci = stats([e[1] for e in episodes])
    return dict(
        episodes=n,
        length_mean=length_mean, length_std=length_std, length_ci95=length_ci,
        return_mean=return_mean, return_std=return_std, return_ci95=return_ci,
        success_rate=sum(1 for e in episodes if e[2]) / n,
    )


def compare(binary, policy, episodes, seed, preset):
    """(python summary, rollout report)."""
    report = rollout(binary, policy, episodes, seed, preset)
    env = env_for(report["config"])
    return summary(play(env, POLICIES[policy], episodes, seed)), report


def std_of_mean(s, field):
    return s[field.replace("_mean", "_std")] / math.sqrt(s["episodes"])


def std_from_ci(report, field):
    lo, hi = report[field.replace("_mean", "_ci95")]
    return (hi - lo) / (2 * Z95)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--episodes", type=int, default=1000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--preset", choices=["reference", "paper"], default="reference")
    p.add_argument("--policy", nargs="+", default=["heuristic", "random"])
    root = Path(__file__).resolve().parents[2]
    p.add_argument("--binary", default=root / "target/release/env-pistonball")
    args = p.parse_args()
    for policy in args.policy:
        ours, ref = compare(args.binary, policy, args.episodes, args.seed, args.preset)
        print(f"{policy}, preset {args.preset}, {args.episodes} episodes, seed {args.seed}")
        for field in ("length_mean", "return_mean"):
            se = math.hypot(std_of_mean(ours, field), std_from_ci(ref, field))
            z = (ours[field] - ref[field]) / se if se > 0 else 0.0
            lo, hi = ref[field.replace("_mean", "_ci95")]
            inside = "inside" if lo <= ours[field] <= hi else "OUTSIDE"
            print(f"  {field:12s} python {ours[field]:9.4f}  rollout {ref[field]:9.4f} "
                  f"[{lo:.4f}, {hi:.4f}]  python {inside} rollout's 95% CI, z = {z:+.2f}")
        print(f"  success_rate python {ours['success_rate']:9.4f}  rollout {ref['success_rate']:9.4f} "
              f"[{ref['success_ci95'][0]:.4f}, {ref['success_ci95'][1]:.4f}]")


if __name__ == "__main__":
    sys.exit(main())
