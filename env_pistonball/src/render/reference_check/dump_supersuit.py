"""Dumps reference frames and the SuperSuit-preprocessed stacks (the CleanRL
tutorial's color_reduction_v0 -> resize_v1(64, 64) -> frame_stack_v1(4)) for
tests/render_reference.rs.

Usage: python3 dump_supersuit.py OUT_DIR N_PISTONS STEPS SEED
Needs supersuit 3.11.0, tinyscaler 1.2.8 and the packages of dump_frames.py.
Writes OUT_DIR/frame_TTTT.bin (H x W x 3 u8) and OUT_DIR/stack_TTTT.bin
(n x 4 x 64 x 64 u8, oldest frame first), and OUT_DIR/steps.txt.
"""
import os
import sys

import numpy as np
from pettingzoo.butterfly import pistonball_v6
from supersuit import color_reduction_v0, frame_stack_v1, resize_v1

out, n, steps, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
os.makedirs(out, exist_ok=True)
env = pistonball_v6.parallel_env(n_pistons=n, continuous=False, render_mode="rgb_array", max_cycles=125)
env = frame_stack_v1(resize_v1(color_reduction_v0(env), 64, 64), 4)
obs, _ = env.reset(seed=seed)
raw = env.unwrapped
rng = np.random.default_rng(seed)


def snap(t, obs):
    raw.state().tofile(os.path.join(out, f"frame_{t:04d}.bin"))
    stack = np.stack([obs[f"piston_{i}"] for i in range(n)]).transpose(0, 3, 1, 2)
    stack.astype(np.uint8).tofile(os.path.join(out, f"stack_{t:04d}.bin"))


snap(0, obs)
done = 0
for t in range(1, steps + 1):
    obs, _, term, trunc, _ = env.step({a: int(rng.integers(0, 3)) for a in env.agents})
    if not obs:
        break
    snap(t, obs)
    done = t
    if any(term.values()) or any(trunc.values()):
        break
with open(os.path.join(out, "steps.txt"), "w") as f:
    f.write(f"{n} {done}\n")
print(f"{done} steps in {out}")
