"""How much of the real multiwalker_v9's step is Box2D's own (C++) world step.

Runs timing.py's loop (5000 parallel steps, 3 walkers, uniform random actions,
resets included) with `b2World.Step` wrapped in a timer, and prints the
steps/s, the mean time per env step inside `Step` (the compiled solver:
180 velocity and 60 position iterations) and outside it (Python: the env's
step, its lidar callbacks, observations, PettingZoo's wrappers), and the
steps/s that `Step` alone would allow.

    /tmp/mwvenv9/bin/python scripts/multiwalker_probe/box2d_share.py
"""
import time
import warnings

warnings.filterwarnings("ignore")
import Box2D  # noqa: E402
import numpy as np  # noqa: E402
from pettingzoo.sisl import multiwalker_v9 as mw  # noqa: E402

spent = [0.0, 0]
step = Box2D.b2World.Step


def timed_step(self, *args):
    t = time.perf_counter()
    out = step(self, *args)
    spent[0] += time.perf_counter() - t
    spent[1] += 1
    return out


Box2D.b2World.Step = timed_step

env = mw.parallel_env(n_walkers=3)
rng = np.random.default_rng(0)
env.reset(seed=0)
steps = 0
t0 = time.perf_counter()
while steps < 5000:
    env.step({a: rng.uniform(-1, 1, 4).astype(np.float32) for a in env.agents})
    steps += 1
    if not env.agents:
        env.reset()
dt = time.perf_counter() - t0
inside = spent[0] / steps
print(
    f"{steps} steps in {dt:.2f} s: {steps / dt:.0f} steps/s; world.Step called {spent[1]} times, "
    f"{1e6 * inside:.1f} us per env step inside Box2D's Step, {1e6 * (dt / steps - inside):.1f} us outside; "
    f"Step alone would allow {1 / inside:.0f} steps/s"
)
