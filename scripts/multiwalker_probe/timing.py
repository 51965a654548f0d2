"""Steps/s of the real multiwalker_v9: 5000 parallel steps, 3 walkers, uniform
random actions, resets included, one process.

With --box2d, pybox2d's `b2World.Step` is wrapped in a timer as well, and a
second line gives the time per env step inside Box2D's own (C++) step (180
velocity and 60 position iterations) and outside it (Python: the env's step,
its lidar callbacks, observations, PettingZoo's wrappers), and the steps/s
that `Step` alone would allow. The wrapper costs a little, so the first line
of a --box2d run is not the plain reference figure.

    /tmp/mwvenv9/bin/python scripts/multiwalker_probe/timing.py [--box2d]
"""
import sys
import time
import warnings

warnings.filterwarnings("ignore")
import numpy as np  # noqa: E402
from pettingzoo.sisl import multiwalker_v9 as mw  # noqa: E402

in_step = [0.0]
if "--box2d" in sys.argv[1:]:
    import Box2D

    step = Box2D.b2World.Step

    def timed_step(self, *args):
        t = time.perf_counter()
        out = step(self, *args)
        in_step[0] += time.perf_counter() - t
        return out

    Box2D.b2World.Step = timed_step

env = mw.parallel_env(n_walkers=3); rng = np.random.default_rng(0)
obs,_ = env.reset(seed=0); steps = 0; resets = 0; tr = 0.0
t0 = time.perf_counter()
while steps < 5000:
    obs, r, te, tu, _ = env.step({a: rng.uniform(-1,1,4).astype(np.float32) for a in env.agents}); steps += 1
    if not env.agents:
        a = time.perf_counter(); env.reset(); tr += time.perf_counter() - a; resets += 1
dt = time.perf_counter() - t0
print(f"{steps} parallel steps, {resets} resets, {dt:.2f} s wall: {steps/dt:.0f} steps/s incl. resets; {steps/(dt-tr):.0f} steps/s excl. resets; mean reset {1000*tr/max(resets,1):.2f} ms")
if in_step[0] > 0:
    inside = in_step[0] / steps
    print(f"{1e6 * inside:.1f} us per env step inside Box2D's Step, {1e6 * (dt / steps - inside):.1f} us outside; Step alone would allow {1 / inside:.0f} steps/s")
