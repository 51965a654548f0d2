import warnings; warnings.filterwarnings("ignore")
import numpy as np
from pettingzoo.sisl import multiwalker_v9 as mw
env = mw.parallel_env(); obs,_ = env.reset(seed=0); b = env.unwrapped.env
h = b.walkers[0].hull
print("hull localCenter", h.localCenter, "mass", h.mass, "I(origin)", h.inertia, "I(centroid)", h.inertia - h.mass*(h.localCenter.x**2+h.localCenter.y**2))
for l in b.walkers[0].legs[:2]: print("leg localCenter", l.localCenter)
print("pkg localCenter", b.package.localCenter)
rng = np.random.default_rng(1)
for t in range(8): obs,r,te,tr,_ = env.step({a: rng.uniform(-1,1,4).astype(np.float32) for a in env.agents})
h = b.walkers[0].hull; v = h.linearVelocity; o = obs["walker_0"]
print("obs[1]", o[1], "vs 2*w/50", 2*h.angularVelocity/50, "| obs[2]", o[2], "vs 0.12*vx", 0.12*v.x, "| obs[3]", o[3], "vs 0.08*vy", 0.08*v.y)
j = b.walkers[0].joints
print("obs[5]", o[5], "vs speed/4", j[0].speed/4, "obs[7]", o[7], "vs", j[1].speed/6)
# max_cycles small + reward totals
env = mw.parallel_env(max_cycles=5); env.reset(seed=0)
for t in range(5): obs,r,te,tr,_ = env.step({a: np.zeros(4,np.float32) for a in env.agents})
print("max_cycles=5 after 5 steps: agents", env.agents, "term", te, "trunc", tr)
# state after removal
env = mw.parallel_env(terminate_on_fall=False); env.reset(seed=1); rng = np.random.default_rng(5)
while True:
    obs,r,te,tr,_ = env.step({a: rng.uniform(-1,1,4).astype(np.float32) for a in env.agents})
    if any(te.values()): break
try: print("state() after removal shape", env.state().shape)
except Exception as e: print("state() after removal raises", type(e).__name__, e)
