"""Dumps reference Pistonball frames for tests/render_reference.rs.

Usage: python3 dump_frames.py OUT_DIR N_PISTONS STEPS SEED MODE
MODE: d (uniform discrete actions), c (uniform continuous), h (heuristic: a
piston moves down when its centre is left of the ball, up otherwise).
Needs pettingzoo 1.28.0, pygame-ce 2.5.8, pymunk 7.4.0, numpy.
Writes OUT_DIR/meta.txt (one line per frame: t ball_x ball_y ball_angle
piston_y...) and OUT_DIR/frame_TTTT.bin (raw H x W x 3 u8 from state()).
"""
import os
import sys

import numpy as np
from pettingzoo.butterfly import pistonball_v6

out, n, steps, seed, mode = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
os.makedirs(out, exist_ok=True)
env = pistonball_v6.parallel_env(
    n_pistons=n, continuous=(mode == "c"), render_mode="rgb_array", max_cycles=10**6
)
env.reset(seed=seed)
raw = env.unwrapped
rng = np.random.default_rng(seed)
lines = []


def snap(t):
    raw.state().tofile(os.path.join(out, f"frame_{t:04d}.bin"))
    values = [t, float(raw.ball.position[0]), float(raw.ball.position[1]), float(raw.ball.angle)]
    values += [float(p.position[1]) for p in raw.pistonList]
    lines.append(" ".join(repr(v) for v in values))


snap(0)
for t in range(1, steps + 1):
    if mode == "h":
        bx = raw.ball.position[0]
        act = {a: (0 if 60 + 40 * i < bx else 2) for i, a in enumerate(env.agents)}
    elif mode == "c":
        act = {a: np.array([rng.uniform(-1, 1)], dtype=np.float32) for a in env.agents}
    else:
        act = {a: int(rng.integers(0, 3)) for a in env.agents}
    _, _, term, _, _ = env.step(act)
    snap(t)
    if any(term.values()) or not env.agents:
        break
with open(os.path.join(out, "meta.txt"), "w") as f:
    f.write("\n".join(lines) + "\n")
print(f"{len(lines)} frames in {out}")
