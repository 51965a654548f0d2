"""Every body's state (x y angle vx vy w) of the real env after K steps of
zero action from reset(seed=S): walkers' [hull, upper(-1), lower(-1),
upper(+1), lower(+1)], then the package; then how many more zero-action
steps the episode lasts. `env-multiwalker trace --from-state FILE` starts
the port from that state, to tell the start-up from the later dynamics.

    python dump_state.py S K > state.txt"""
import sys, warnings; warnings.filterwarnings("ignore")
import numpy as np
from pettingzoo.sisl import multiwalker_v9 as mw
seed, k = int(sys.argv[1]), int(sys.argv[2])
env = mw.parallel_env(); env.reset(seed=seed); b = env.unwrapped.env
zero = lambda: {a: np.zeros(4, np.float32) for a in env.agents}
for _ in range(k):
    env.step(zero())
for w in b.walkers:
    for bd in [w.hull] + list(w.legs):
        print(bd.position.x, bd.position.y, bd.angle, bd.linearVelocity.x, bd.linearVelocity.y, bd.angularVelocity)
p = b.package
print(p.position.x, p.position.y, p.angle, p.linearVelocity.x, p.linearVelocity.y, p.angularVelocity)
t = 0
while env.agents:
    env.step(zero()); t += 1
print("# ends", t, "steps later")
