import warnings; warnings.filterwarnings("ignore")
import numpy as np
from pettingzoo.sisl import multiwalker_v9 as mw
M = 0x2360ED051FC65DA44385DF649FCCF645; MASK = (1<<128)-1
class P:
    def __init__(s, seed):
        v = [int(x) for x in np.random.SeedSequence(seed).generate_state(4, np.uint64)]
        st, inc = (v[0]<<64)|v[1], (v[2]<<64)|v[3]
        s.inc = ((inc<<1)|1) & MASK
        s.state = ((st + s.inc) * M + s.inc) & MASK   # == rand_pcg Lcg128Xsl64::new(st, inc)
        s.has32 = False; s.buf = 0
    def u64(s):
        s.state = (s.state*M + s.inc) & MASK
        x = ((s.state>>64) ^ s.state) & ((1<<64)-1); r = s.state >> 122
        return ((x >> r) | (x << (64-r))) & ((1<<64)-1)
    def u32(s):
        if s.has32: s.has32 = False; return s.buf
        n = s.u64(); s.has32 = True; s.buf = n >> 32; return n & 0xffffffff
    def uniform(s, a, b): return a + (b-a) * ((s.u64() >> 11) * (1.0/9007199254740992.0))
    def integers(s, lo, hi):   # numpy Lemire, 32-bit path, endpoint exclusive
        re = hi - lo; m = s.u32()*re; left = m & 0xffffffff
        if left < re:
            th = (0xffffffff - (re-1)) % re
            while left < th: m = s.u32()*re; left = m & 0xffffffff
        return lo + (m >> 32)
g = np.random.Generator(np.random.PCG64(np.random.SeedSequence(0))); p = P(0)
print("raw u64 match:", all(int(g.bit_generator.random_raw()) == p.u64() for _ in range(1000)))
def terrain(seed, L=200):
    r = P(seed); S=30.0; TS=14/S; TH=400/S/4; y=TH; v=0.0; counter=20; oneshot=False; ys=[]
    for i in range(L):
        if not oneshot:
            v = 0.8*v + 0.01*np.sign(TH-y)
            if i > 20: v += r.uniform(-1,1)/S
            y += v
        oneshot = False; ys.append(y); counter -= 1
        if counter == 0: counter = r.integers(5, 10); oneshot = True
    return ys, r
ok = True
for seed in range(6):
    env = mw.parallel_env(); env.reset(seed=seed); b = env.unwrapped.env
    ys, r = terrain(seed)
    ok &= (ys == list(b.terrain_y))
print("terrain_y bit-exact from reimplemented PCG64+uniform+integers, seeds 0-5:", ok)
