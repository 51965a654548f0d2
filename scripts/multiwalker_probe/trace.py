import warnings; warnings.filterwarnings("ignore")
import numpy as np
from pettingzoo.sisl import multiwalker_v9 as mw
np.set_printoptions(precision=4, suppress=True, linewidth=160)
for name, act in [("zero", np.zeros(4, np.float32)), ("const(0.5,-0.5,0.5,-0.5)", np.array([0.5,-0.5,0.5,-0.5], np.float32)), ("hip0 only (1,0,0,0)", np.array([1,0,0,0], np.float32))]:
    env = mw.parallel_env(); obs,_ = env.reset(seed=0); b = env.unwrapped.env
    print("==", name, "seed 0, walker_0; columns: step hull_x hull_y hull_angle | obs[1] obs[2] obs[3] | hip0 knee0+1 hip1 knee1+1 (obs 4,6,9,11) | contacts 8,13 | pkg_x pkg_y pkg_angle | reward")
    h = b.walkers[0].hull
    print(0, round(h.position.x,4), round(h.position.y,4), round(h.angle,4), "|", obs["walker_0"][[1,2,3]], "|", obs["walker_0"][[4,6,9,11]], "|", obs["walker_0"][[8,13]], "|", round(b.package.position.x,4), round(b.package.position.y,4), round(b.package.angle,4))
    for t in range(1, 61):
        obs, r, te, tr, _ = env.step({a: act for a in env.agents})
        if t in (1,2,3,5,10,15,20,30,40,60) or not env.agents:
            o = obs["walker_0"]; h = b.walkers[0].hull
            hx = (round(h.position.x,4), round(h.position.y,4), round(h.angle,4)) if h else None
            print(t, hx, "|", o[[1,2,3]], "|", o[[4,6,9,11]], "|", o[[8,13]], "|", round(b.package.position.x,4), round(b.package.position.y,4), round(b.package.angle,4), "|", round(r["walker_0"],5))
        if not env.agents: print("ended at", t); break
