"""SuperSuit's preprocessing chain works on the package, and pixels64 is that chain."""

import numpy as np
import supersuit as ss

import cliplab_pistonball as cp


def chain(env):
    env = ss.color_reduction_v0(env)
    env = ss.resize_v1(env, 64, 64)
    return ss.frame_stack_v1(env, 4)


def test_paper_chain_gives_64x64x4():
    env = chain(cp.parallel_env(n_pistons=15, continuous=False))
    obs, _ = env.reset(seed=0)
    assert env.observation_space("piston_0").shape == (64, 64, 4)
    assert obs["piston_0"].shape == (64, 64, 4) and obs["piston_0"].dtype == np.uint8
    obs, *_ = env.step({a: 2 for a in env.agents})
    assert obs["piston_14"].shape == (64, 64, 4)


def test_pixels64_is_the_chain_once_the_stack_is_full():
    """obs_mode="pixels64" is the chain (stack axis first) from the 3rd step on;
    before that SuperSuit's stack starts from zeros and pixels64 repeats the
    first frame."""
    kwargs = dict(n_pistons=10, continuous=False)
    wrapped = chain(cp.parallel_env(**kwargs))
    fast = cp.parallel_env(obs_mode="pixels64", **kwargs)
    wrapped.reset(seed=4)
    fast.reset(seed=4)
    rng = np.random.default_rng(0)
    for step in range(12):
        actions = {a: int(rng.integers(3)) for a in fast.agents}
        a, *_ = wrapped.step(actions)
        b, *_ = fast.step(actions)
        if step >= 2:
            for agent in fast.agents:
                np.testing.assert_array_equal(a[agent].transpose(2, 0, 1), b[agent])
