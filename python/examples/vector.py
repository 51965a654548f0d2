import numpy as np

from cliplab_pistonball import VectorPistonball

vec = VectorPistonball(num_envs=8, n_pistons=20, continuous=False, obs_mode="vector")
observations, _ = vec.reset(seed=0)  # (8, 20, 15) float32, rewritten in place by every step
rng = np.random.default_rng(0)
for _ in range(300):
    observations, rewards, terminations, truncations, infos = vec.step(rng.integers(0, 3, (8, 20)))
    for e in np.flatnonzero(infos["_episode"]):  # finished here, and already reset
        print(f"env {e}: return {infos['episode']['r'][e]:.2f}, length {infos['episode']['l'][e]}")
