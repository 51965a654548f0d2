import warnings; warnings.filterwarnings("ignore")
import numpy as np, time
from pettingzoo.sisl import multiwalker_v9 as mw
env = mw.parallel_env(n_walkers=3); rng = np.random.default_rng(0)
env.reset(seed=0); steps = 0; resets = 0; tr = 0.0; t0 = time.perf_counter()
while steps < 5000:
    env.step({a: rng.uniform(-1,1,4).astype(np.float32) for a in env.agents}); steps += 1
    if not env.agents:
        a = time.perf_counter(); env.reset(); tr += time.perf_counter() - a; resets += 1
dt = time.perf_counter() - t0
print(steps/dt, "steps/s incl. resets;", steps/(dt-tr), "excl.;", 1000*tr/resets, "ms/reset")
