"""Episode statistics of the real multiwalker_v9 under a policy, as
`env-multiwalker rollout --policy random|gait --episodes N --json` prints
them for the rapier port: length, return per walker (mean over agents),
package travel along x, and the rates of endings, with 95% intervals
(normal for means, Wilson for rates).

One environment, reset(seed=SEED) once and then reset() (the env stream
runs on, as the port's batch does). Random actions: i.i.d. uniform
[-1, 1]^4 from np.random.default_rng(SEED).

    python compare_stats.py [--policy random|gait|zero] [--episodes N] [--seed S]
"""
import argparse
import json
import math
import os
import sys
import warnings

warnings.filterwarnings("ignore")
import numpy as np
from pettingzoo.sisl import multiwalker_v9 as mw
from pettingzoo.sisl.multiwalker.multiwalker_base import TERRAIN_GRASS, TERRAIN_STEP

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import gait  # noqa: E402


def mean_ci(v):
    n = len(v)
    m = sum(v) / max(n, 1)
    sd = math.sqrt(sum((x - m) ** 2 for x in v) / max(n - 1, 1))
    half = 1.96 * sd / math.sqrt(max(n, 1))
    return {"mean": round(m, 4), "sd": round(sd, 4), "ci95": [round(m - half, 4), round(m + half, 4)]}


def rate_ci(k, n):
    n = max(n, 1)
    p = k / n
    z2 = 1.96 ** 2
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = 1.96 * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    return {"rate": round(p, 4), "ci95": [round(max(0.0, centre - half), 4), round(min(1.0, centre + half), 4)]}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--policy", default="random", choices=["random", "gait", "zero"])
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    env = mw.parallel_env()
    b = env.unwrapped.env
    rng = np.random.default_rng(args.seed)
    lengths, returns, travel = [], [], []
    fell = pkg_fell = capped = success = 0
    for ep in range(args.episodes):
        obs, _ = env.reset(seed=args.seed) if ep == 0 else env.reset()
        x0 = b.package.position.x
        agents = list(env.agents)
        ret = {a: 0.0 for a in agents}
        t = 0
        while env.agents:
            if args.policy == "random":
                acts = {a: rng.uniform(-1, 1, 4).astype(np.float32) for a in env.agents}
            elif args.policy == "gait":
                acts = {a: gait.action(obs[a], t) for a in env.agents}
            else:
                acts = {a: np.zeros(4, np.float32) for a in env.agents}
            obs, r, te, tr, _ = env.step(acts)
            for a, v in r.items():
                ret[a] += float(v)
            t += 1
        lengths.append(t)
        returns.append(sum(ret.values()) / len(agents))
        travel.append(b.package.position.x - x0)
        fell += int(any(b.fallen_walkers))
        pkg_fell += int(b.game_over)
        capped += int(t >= b.max_cycles)
        success += int(b.package.position.x > (b.terrain_length - TERRAIN_GRASS) * TERRAIN_STEP)
    n = len(lengths)
    out = {"side": "box2d", "policy": args.policy, "episodes": n, "n_walkers": b.n_walkers,
           "length": mean_ci(lengths), "return_per_walker": mean_ci(returns),
           "package_travel": mean_ci(travel), "walker_fell": rate_ci(fell, n),
           "package_fell": rate_ci(pkg_fell, n), "at_max_cycles": rate_ci(capped, n),
           "success": rate_ci(success, n)}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
