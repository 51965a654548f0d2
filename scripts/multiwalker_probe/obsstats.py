import warnings; warnings.filterwarnings("ignore")
import numpy as np
from pettingzoo.sisl import multiwalker_v9 as mw
env = mw.parallel_env(); rng = np.random.default_rng(2026); O = []; asleep = 0; bodies = 0
for ep in range(50):
    obs,_ = env.reset(seed=ep); b = env.unwrapped.env
    while env.agents:
        obs, r, te, tr, _ = env.step({a: rng.uniform(-1,1,4).astype(np.float32) for a in env.agents})
        O += [obs[a] for a in obs]
O = np.array(O)
print("samples", O.shape)
for k in range(31): print(k, f"{O[:,k].mean():.4f} {O[:,k].std():.4f} {O[:,k].min():.4f} {O[:,k].max():.4f}")
# sleeping under zero actions
env = mw.parallel_env(); env.reset(seed=0); b = env.unwrapped.env; z = np.zeros(4, np.float32); t = 0; ns = 0
while env.agents:
    env.step({a: z for a in env.agents}); t += 1
    ns += sum((not x.awake) for w in b.walkers if w.hull for x in [w.hull] + w.legs) + (not b.package.awake)
print("zero-action episode steps", t, "asleep body-steps", ns)
