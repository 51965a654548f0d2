import warnings; warnings.filterwarnings("ignore")
import numpy as np, time, sys
from pettingzoo.sisl import multiwalker_v9 as mw
from gymnasium.utils import seeding

def mk(**kw):
    return mw.parallel_env(**kw)

# 1. same seed -> same first obs; different resets
e = mk(); o1,_ = e.reset(seed=7); o2,_ = e.reset(seed=7); o3,_ = e.reset()
print("same seed identical first obs:", all(np.array_equal(o1[a], o2[a]) for a in o1))
print("unseeded reset after seeded differs:", not all(np.array_equal(o1[a], o3[a]) for a in o1))
b = e.unwrapped.env
print("seed_val after reset(seed=7):", b.seed_val)
print("walker rng first uniform(-5,5) for seed 0/7:", seeding.np_random(0)[0].uniform(-5,5), seeding.np_random(7)[0].uniform(-5,5))

# 2. determinism: two fresh env instances, same seed, same actions
def traj(seed, n=300, actseed=123):
    env = mk(); obs,_ = env.reset(seed=seed); rng = np.random.default_rng(actseed)
    out = []
    for t in range(n):
        acts = {a: rng.uniform(-1,1,4).astype(np.float32) for a in env.agents}
        obs, r, te, tr, _ = env.step(acts)
        out.append(np.concatenate([obs[a] for a in sorted(obs)] + [np.array([r[a] for a in sorted(r)])]))
        if not env.agents: break
    return np.array(out)
A = traj(3); B = traj(3)
print("determinism same seed+actions: steps", len(A), len(B), "bit-identical:", A.shape==B.shape and np.array_equal(A,B))
sys.stdout.flush()
