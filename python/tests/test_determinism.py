"""Same seed and configuration: the same episodes, bit for bit."""

import numpy as np
import pytest

import cliplab_pistonball as cp


def play(env, seed, episodes, action_seed):
    """Every array the environment returned over `episodes` episodes."""
    rng = np.random.default_rng(action_seed)
    out = []
    for k in range(episodes):
        obs, _ = env.reset(seed=seed if k == 0 else None)
        out.append([obs[a].copy() for a in env.agents])
        while env.agents:
            actions = {a: env.action_space(a).sample() for a in env.agents}
            if not env.continuous:
                actions = {a: int(rng.integers(3)) for a in env.agents}
            else:
                actions = {a: rng.uniform(-1, 1, 1).astype(np.float32) for a in env.agents}
            obs, rew, term, trunc, _ = env.step(actions)
            out.append([obs[a].copy() for a in obs] + [rew, term, trunc])
    return out


def same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert len(x) == len(y)
        for u, v in zip(x, y):
            if isinstance(u, np.ndarray):
                np.testing.assert_array_equal(u, v)
            else:
                assert u == v


@pytest.mark.parametrize("obs_mode", cp.OBS_MODES)
@pytest.mark.parametrize("continuous", [False, True])
def test_same_seed_same_episodes(obs_mode, continuous):
    kwargs = dict(n_pistons=8, continuous=continuous, obs_mode=obs_mode, max_cycles=40)
    first = play(cp.parallel_env(**kwargs), seed=123, episodes=2, action_seed=5)
    again = play(cp.parallel_env(**kwargs), seed=123, episodes=2, action_seed=5)
    same(first, again)
    # And the same environment object, reseeded, replays them.
    env = cp.parallel_env(**kwargs)
    play(env, seed=7, episodes=1, action_seed=1)
    same(first, play(env, seed=123, episodes=2, action_seed=5))


def test_other_seed_other_start():
    a, _ = cp.parallel_env(obs_mode="vector").reset(seed=1)
    b, _ = cp.parallel_env(obs_mode="vector").reset(seed=2)
    assert any(not np.array_equal(a[k], b[k]) for k in a)


def test_reset_without_seed_goes_on_with_the_stream():
    env = cp.parallel_env(obs_mode="vector")
    first, _ = env.reset(seed=9)
    second, _ = env.reset()
    assert any(not np.array_equal(first[k], second[k]) for k in first)
    again_first, _ = env.reset(seed=9)
    again_second, _ = env.reset()
    for k in first:
        np.testing.assert_array_equal(first[k], again_first[k])
        np.testing.assert_array_equal(second[k], again_second[k])


def test_vector_same_seed_same_arrays():
    def run():
        vec = cp.VectorPistonball(num_envs=3, n_pistons=5, continuous=False, obs_mode="pixels64", max_cycles=15)
        rng = np.random.default_rng(0)
        vec.reset(seed=77)
        out = [vec.observations.copy()]
        for _ in range(40):
            obs, rew, term, trunc, info = vec.step(rng.integers(0, 3, (3, 5)))
            out += [obs.copy(), rew.copy(), term.copy(), trunc.copy(), info["final_observation"].copy()]
        return out

    for x, y in zip(run(), run()):
        np.testing.assert_array_equal(x, y)
