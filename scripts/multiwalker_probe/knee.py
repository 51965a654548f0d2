import warnings; warnings.filterwarnings("ignore")
import numpy as np
from pettingzoo.sisl import multiwalker_v9 as mw
env = mw.parallel_env(); rng = np.random.default_rng(2026); rows = []
for ep in range(50):
    obs,_ = env.reset(seed=ep); t = 0
    while env.agents:
        obs, r, te, tr, _ = env.step({a: rng.uniform(-1,1,4).astype(np.float32) for a in env.agents}); t += 1
        for a in obs:
            o = obs[a]; rows.append((ep, t, a, any(te.values()), o[6]-1, o[11]-1, o[4], o[9]))
R = np.array([(x[4], x[5], x[6], x[7], x[3], x[1]) for x in rows])
kn = np.maximum(R[:,0], R[:,1]); viol = kn > -0.1 + 0.05
print("knee > upper+0.05 in", viol.sum(), "of", len(R), "; of those terminal:", R[viol,4].sum(), "; step idx of those:", np.unique(R[viol,5]).astype(int)[:30])
hp = np.minimum(R[:,2], R[:,3]); v2 = hp < -0.85
print("hip < -0.85 in", v2.sum(), "terminal", R[v2,4].sum())
nt = R[R[:,4]==0]; print("non-terminal steps: knee max", max(nt[:,0].max(), nt[:,1].max()), "knee min", min(nt[:,0].min(), nt[:,1].min()), "hip min/max", min(nt[:,2].min(), nt[:,3].min()), max(nt[:,2].max(), nt[:,3].max()))
