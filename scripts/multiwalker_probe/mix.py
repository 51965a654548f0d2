import warnings; warnings.filterwarnings("ignore")
import numpy as np
from pettingzoo.sisl import multiwalker_v9 as mw
env = mw.parallel_env(); env.reset(seed=0); b = env.unwrapped.env; seen = {}
for t in range(40):
    env.step({a: np.zeros(4, np.float32) for a in env.agents})
    for c in b.world.contacts:
        fa, fb = c.fixtureA, c.fixtureB
        key = tuple(sorted([round(fa.friction,3), round(fb.friction,3)]))
        seen[key] = (round(c.friction,4), c.restitution)
print(seen)
