import warnings; warnings.filterwarnings("ignore")
import numpy as np
from pettingzoo.sisl import multiwalker_v9 as mw
env = mw.parallel_env(); rng = np.random.default_rng(2026); shown = 0
for ep in range(10):
    obs,_ = env.reset(seed=ep); b = env.unwrapped.env; t = 0
    while env.agents and shown < 6:
        acts = {a: rng.uniform(-1,1,4).astype(np.float32) for a in env.agents}
        obs, r, te, tr, _ = env.step(acts); t += 1
        for k, w in enumerate(b.walkers):
            if w.hull is None: continue
            for jj in (1, 3):
                j = w.joints[jj]
                if j.angle > 0.0 and shown < 6:
                    shown += 1
                    print(f"ep{ep} t{t} walker{k} joint{jj} angle {j.angle:.3f} limits ({j.lowerLimit:.2f},{j.upperLimit:.2f}) limitOn {j.limitEnabled} bodyA {j.bodyA.angle:.3f} bodyB {j.bodyB.angle:.3f} speed {j.speed:.2f} act {acts['walker_%d'%k][jj]:.2f} contacts {[c.other.fixtures[0].filterData.groupIndex for c in j.bodyB.contacts if c.contact.touching]}")
