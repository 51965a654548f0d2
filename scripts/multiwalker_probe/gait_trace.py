"""walker_0 of the real env under the scripted gait (gait.py), seed 0: hull
position and angle, the four joint angles and the package, every 4 steps,
as `env-multiwalker trace --gait --steps 60` prints them for the port."""
import os, sys, warnings; warnings.filterwarnings("ignore")
import numpy as np
from pettingzoo.sisl import multiwalker_v9 as mw
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import gait
env = mw.parallel_env(); obs, _ = env.reset(seed=0); b = env.unwrapped.env
w = b.walkers[0]
for t in range(0, 61):
    if t > 0:
        obs, *_ = env.step({a: gait.action(obs[a], t - 1) for a in env.agents})
        if not env.agents: print("ended at step", t); break
    if t % 4 == 0:
        h = w.hull
        print(f"{t:3d} hull ({h.position.x:.3f}, {h.position.y:.3f}) ang {h.angle:+.3f} vx {h.linearVelocity.x:+.3f} joints",
              " ".join(f"{j.angle:+.3f}" for j in w.joints), f"contacts {int(w.legs[1].ground_contact)}{int(w.legs[3].ground_contact)} pkg ({b.package.position.x:.3f}, {b.package.position.y:.3f})")
