"""Reference fixtures for env_multiwalker's tests: numpy's SeedSequence
words, the first raw PCG64 draws, terrain_y and the first observation for a
few seeds. Run: /tmp/mwvenv9/bin/python scripts/multiwalker_probe/fixtures.py
> env_multiwalker/tests/fixtures/reference.txt"""
import warnings; warnings.filterwarnings("ignore")
import numpy as np
from pettingzoo.sisl import multiwalker_v9 as mw
for seed in [0, 1, 7, 2**32 + 5, 2**64 - 1]:
    w = np.random.SeedSequence(seed).generate_state(4, np.uint64)
    print("seedseq", seed, " ".join(str(int(x)) for x in w))
    g = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed)))
    print("raw", seed, " ".join(str(int(g.bit_generator.random_raw())) for _ in range(4)))
for seed in [0, 1, 7]:
    env = mw.parallel_env(position_noise=0.0, angle_noise=0.0)
    obs, _ = env.reset(seed=seed)
    b = env.unwrapped.env
    print("terrain", seed, " ".join(repr(float(y)) for y in b.terrain_y))
    F = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed))).uniform(-5, 5)
    print("force", seed, repr(float(F)))
    for a in env.agents:
        print("obs0", seed, a, " ".join(repr(float(v)) for v in obs[a]))
