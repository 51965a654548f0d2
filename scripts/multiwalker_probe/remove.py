import warnings; warnings.filterwarnings("ignore")
import numpy as np
from pettingzoo.sisl import multiwalker_v9 as mw
for kw in [dict(terminate_on_fall=False, remove_on_fall=True), dict(terminate_on_fall=False, remove_on_fall=False), dict(terminate_on_fall=False, shared_reward=False)]:
    env = mw.parallel_env(**kw); obs,_ = env.reset(seed=1); b = env.unwrapped.env
    rng = np.random.default_rng(5); t = 0; first = None
    print("==", kw)
    while env.agents and t < 500:
        obs, r, te, tr, _ = env.step({a: rng.uniform(-1,1,4).astype(np.float32) for a in env.agents}); t += 1
        if first is None and any(te.values()):
            first = t
        if first is not None and t <= first + 3:
            print(t, "agents after", env.agents, "rewards", {a: round(v,3) for a, v in r.items()}, "term", {a:v for a,v in te.items()}, "obs keys", sorted(obs), "hulls", [w.hull is not None for w in b.walkers], "fallen", b.fallen_walkers.astype(int))
    print("ended t", t, "game_over", b.game_over, "fallen", b.fallen_walkers.astype(int))
