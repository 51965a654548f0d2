import warnings; warnings.filterwarnings("ignore")
import numpy as np, time
from pettingzoo.sisl import multiwalker_v9 as mw
env = mw.parallel_env(n_walkers=3); rng = np.random.default_rng(0)
obs,_ = env.reset(seed=0); steps = 0; resets = 0; tr = 0.0
t0 = time.perf_counter()
while steps < 5000:
    obs, r, te, tu, _ = env.step({a: rng.uniform(-1,1,4).astype(np.float32) for a in env.agents}); steps += 1
    if not env.agents:
        a = time.perf_counter(); env.reset(); tr += time.perf_counter() - a; resets += 1
dt = time.perf_counter() - t0
print(f"{steps} parallel steps, {resets} resets, {dt:.2f} s wall: {steps/dt:.0f} steps/s incl. resets; {steps/(dt-tr):.0f} steps/s excl. resets; mean reset {1000*tr/max(resets,1):.2f} ms")
