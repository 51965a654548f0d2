import warnings; warnings.filterwarnings("ignore")
import numpy as np, math
from pettingzoo.sisl import multiwalker_v9 as mw
import pettingzoo; print("pettingzoo", pettingzoo.__version__)
env = mw.parallel_env()
obs, info = env.reset(seed=0)
print("agents", env.agents, env.possible_agents)
a0 = env.agents[0]
print("obs space", env.observation_space(a0), "act space", env.action_space(a0))
print("obs dtype", obs[a0].dtype, obs[a0].shape, "info", info)
base = env.unwrapped.env
print("state space", base.state_space)
np.set_printoptions(precision=6, suppress=True, linewidth=150)
for a in env.agents: print(a, obs[a])
w = base.world
print("gravity", w.gravity, "sleep", w.allowSleeping)
print("package_scale", base.package_scale, "package_length", base.package_length)
print("start_x", base.start_x)
p = base.package
print("package pos", p.position, "mass", p.mass, "I", p.inertia, "verts", p.fixtures[0].shape.vertices)
f = p.fixtures[0]; print(" pkg filter cat/mask/group", f.filterData.categoryBits, f.filterData.maskBits, f.filterData.groupIndex, "fric", f.friction)
for k, wk in enumerate(base.walkers):
    h = wk.hull
    print("walker", k, "walker_id", wk.walker_id, "hull pos", h.position, "angle", h.angle, "mass", h.mass, "I", h.inertia, "vel", h.linearVelocity)
    hf = h.fixtures[0]; print("  hull filter", hf.filterData.categoryBits, hf.filterData.maskBits, hf.filterData.groupIndex, "fric", hf.friction, "dens", hf.density)
    for j, l in enumerate(wk.legs):
        lf = l.fixtures[0]
        print("  leg", j, "pos", l.position, "angle", round(l.angle,4), "mass", round(l.mass,5), "I", round(l.inertia,6), "fric", lf.friction, "filter", lf.filterData.categoryBits, lf.filterData.maskBits, lf.filterData.groupIndex)
    for j, jt in enumerate(wk.joints):
        print("  joint", j, "angle", round(jt.angle,4), "limits", (jt.lowerLimit, jt.upperLimit), "ref", jt.referenceAngle if hasattr(jt,"referenceAngle") else None, "motor", jt.motorEnabled, "limitOn", jt.limitEnabled, "motorSpeed", jt.motorSpeed, "anchorA", jt.anchorA, "anchorB", jt.anchorB)
t = base.terrain
print("n terrain bodies", len(t), "terrain_x[:3]", base.terrain_x[:3], "last x", base.terrain_x[-1])
tf = t[0].fixtures[0]; print("terrain fixture", type(tf.shape).__name__, "fric", tf.friction, "filter", tf.filterData.categoryBits, tf.filterData.maskBits, tf.filterData.groupIndex)
print("terrain_y first 25", np.round(base.terrain_y[:25], 4))
print("terrain_y min/max", min(base.terrain_y), max(base.terrain_y))
print("success x", (base.terrain_length - 10) * 14/30)
# lidar endpoints
wk = base.walkers[0]
for i, l in enumerate(wk.lidar):
    print("lidar", i, "fraction", round(l.fraction,4), "p2", l.p2)
print("state()", env.state().shape)
