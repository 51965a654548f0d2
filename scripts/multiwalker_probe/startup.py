"""The first steps after reset(seed=0) under zero action: walker_0's bodies
(position, angle, velocity, angular velocity), its joint angles and the
package, to see how Box2D closes the reset pose's hip gap (reference 2.3)."""
import warnings; warnings.filterwarnings("ignore")
import numpy as np
from pettingzoo.sisl import multiwalker_v9 as mw

env = mw.parallel_env(); env.reset(seed=0); b = env.unwrapped.env
w = b.walkers[0]
names = ["hull", "upper-1", "lower-1", "upper+1", "lower+1"]
def show(t):
    bodies = [w.hull] + list(w.legs)
    print(f"step {t}")
    for nm, bd in zip(names, bodies):
        p, v = bd.position, bd.linearVelocity
        print(f"  {nm:8s} pos ({p.x:.4f}, {p.y:.4f}) ang {bd.angle:+.4f} vel ({v.x:+.4f}, {v.y:+.4f}) w {bd.angularVelocity:+.4f}")
    print("  joints", " ".join(f"{j.angle:+.4f}/{j.speed:+.4f}" for j in w.joints),
          "contacts", [int(l.ground_contact) for l in w.legs[1::2]],
          f"package y {b.package.position.y:.4f} vy {b.package.linearVelocity.y:+.4f}")
show(0)
for t in range(1, 9):
    env.step({a: np.zeros(4, np.float32) for a in env.agents})
    show(t)
