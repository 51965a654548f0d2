import warnings; warnings.filterwarnings("ignore")
from pettingzoo.sisl import multiwalker_v9 as mw
import Box2D
env = mw.parallel_env(); env.reset(seed=0)
b = env.unwrapped.env
wk = b.walkers[0]
print([a for a in dir(wk.joints[0]) if 'ef' in a or 'ngle' in a])
d = Box2D.b2.revoluteJointDef(bodyA=wk.hull, bodyB=wk.legs[0], localAnchorA=(0,0), localAnchorB=(0,0))
print("def referenceAngle from kwargs:", d.referenceAngle)
for j in wk.joints: print(j.angle, j.bodyB.angle - j.bodyA.angle)
import inspect, Box2D.Box2D as B
src = inspect.getsource(B.b2RevoluteJointDef.__init__) if hasattr(B.b2RevoluteJointDef,'__init__') else ''
print(src[:1500])
