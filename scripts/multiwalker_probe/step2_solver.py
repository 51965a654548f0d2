"""Box2D's step 2 as a pure position solve, seed 0, zero action: after step 1
every walker's velocities are zeroed and gravity is switched off, then one
Step(1/50, 180, ITERS). Prints walker W's knee gaps (|anchorA - anchorB| per
joint) and its lower(-1) leg. MODE: base, nolimit (joint limits off),
nocontact (walker W's legs made sensors). For W = 2 the knees stay 0.33 m
open with contacts (at 60 or 300 iterations) and close without them
(docs/measurements/multiwalker-fidelity-2026-12-24.md).

    python step2_solver.py [MODE] [W] [ITERS]"""
import sys, warnings; warnings.filterwarnings("ignore")
import numpy as np
from pettingzoo.sisl import multiwalker_v9 as mw
mode = sys.argv[1] if len(sys.argv) > 1 else "base"
wi = int(sys.argv[2]) if len(sys.argv) > 2 else 2
iters = int(sys.argv[3]) if len(sys.argv) > 3 else 60
env = mw.parallel_env(); env.reset(seed=0); b = env.unwrapped.env
env.step({a: np.zeros(4, np.float32) for a in env.agents})
w = b.walkers[wi]
for ww in b.walkers:
    for bd in [ww.hull] + list(ww.legs):
        bd.linearVelocity = (0, 0); bd.angularVelocity = 0
b.world.gravity = (0, 0)
if mode == "nolimit":
    for j in w.joints: j.limitEnabled = False
if mode == "nocontact":
    for l in w.legs:
        for f in l.fixtures: f.sensor = True
b.world.Step(1 / 50, 180, iters)
print(mode, "walker", wi, "iterations", iters, "joint gaps", [round((j.anchorA - j.anchorB).length, 4) for j in w.joints],
      "lower-1", (round(w.legs[1].position.x, 4), round(w.legs[1].position.y, 4), round(w.legs[1].angle, 4)))
