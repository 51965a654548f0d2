"""Every body's state (x y angle vx vy w) of the real env after K steps of
zero action (or the scripted gait of gait.py) from reset(seed=S): walkers' [hull, upper(-1), lower(-1),
upper(+1), lower(+1)], then the package; then how many more zero-action
steps (same policy) the episode lasts. `env-multiwalker trace --from-state FILE` starts
the port from that state, to tell the start-up from the later dynamics.

    python dump_state.py S K [zero|gait] > state.txt"""
import os, sys, warnings; warnings.filterwarnings("ignore")
import numpy as np
from pettingzoo.sisl import multiwalker_v9 as mw
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import gait
seed, k = int(sys.argv[1]), int(sys.argv[2])
policy = sys.argv[3] if len(sys.argv) > 3 else "zero"
env = mw.parallel_env(); obs, _ = env.reset(seed=seed); b = env.unwrapped.env
t = 0
def act():
    if policy == "gait":
        return {a: gait.action(obs[a], t) for a in env.agents}
    return {a: np.zeros(4, np.float32) for a in env.agents}
for _ in range(k):
    obs, *_ = env.step(act()); t += 1
for w in b.walkers:
    for bd in [w.hull] + list(w.legs):
        print(bd.position.x, bd.position.y, bd.angle, bd.linearVelocity.x, bd.linearVelocity.y, bd.angularVelocity)
p = b.package
print(p.position.x, p.position.y, p.angle, p.linearVelocity.x, p.linearVelocity.y, p.angularVelocity)
more = 0
while env.agents:
    obs, *_ = env.step(act()); t += 1; more += 1
print("# ends", more, "steps later")
