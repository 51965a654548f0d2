"""VectorPistonball: in-place arrays, automatic reset, and the same games as parallel_env."""

import numpy as np
import pytest

import cliplab_pistonball as cp


@pytest.mark.parametrize("obs_mode", cp.OBS_MODES)
def test_shapes_dtypes_and_in_place(obs_mode):
    vec = cp.VectorPistonball(num_envs=3, n_pistons=7, obs_mode=obs_mode)
    single = cp.parallel_env(n_pistons=7, obs_mode=obs_mode)
    space = single.observation_space("piston_0")
    assert vec.single_observation_space == space
    assert vec.single_action_space == single.action_space("piston_0")
    obs, infos = vec.reset(seed=0)
    assert obs is vec.observations and infos == {}
    assert obs.shape == (3, 7, *space.shape) and obs.dtype == space.dtype
    assert vec.observation_space.contains(obs)
    out = vec.step(vec.action_space.sample())
    # The very same arrays, written in place.
    assert out[0] is vec.observations and out[1] is vec.rewards
    assert out[2] is vec.terminations and out[3] is vec.truncations
    assert vec.rewards.shape == (3, 7) and vec.rewards.dtype == np.float32
    assert vec.terminations.shape == (3,) and vec.terminations.dtype == np.bool_


def test_env_e_plays_the_games_of_seed_plus_e():
    """Environment e after reset(seed=s) is parallel_env on seed s + e from its
    second episode on (env_pistonball's batches start each stream with a reset),
    and finished environments restart by themselves with final_observation set."""
    kwargs = dict(n_pistons=6, continuous=False, obs_mode="vector", max_cycles=12)
    n_envs, seed = 3, 40
    vec = cp.VectorPistonball(num_envs=n_envs, **kwargs)
    vec.reset(seed=seed)
    singles = []
    for e in range(n_envs):
        env = cp.parallel_env(**kwargs)
        env.reset(seed=seed + e)
        obs, _ = env.reset()
        np.testing.assert_array_equal(vec.observations[e], np.stack([obs[a] for a in env.possible_agents]))
        singles.append(env)
    rng = np.random.default_rng(3)
    finished = 0
    for _ in range(40):
        actions = rng.integers(0, 3, (n_envs, 6))
        obs, rew, term, trunc, info = vec.step(actions)
        for e, env in enumerate(singles):
            o, r, te, tr, _ = env.step({a: int(actions[e, i]) for i, a in enumerate(env.possible_agents)})
            last = np.stack([o[a] for a in env.possible_agents])
            np.testing.assert_array_equal(rew[e], [r[a] for a in env.possible_agents])
            assert term[e] == te["piston_0"] and trunc[e] == tr["piston_0"]
            assert info["_final_observation"][e] == (te["piston_0"] or tr["piston_0"])
            if not env.agents:
                finished += 1
                np.testing.assert_array_equal(info["final_observation"][e], last)
                assert info["episode"]["l"][e] == env.frames
                assert info["episode"]["success"][e] == te["piston_0"]
                o, _ = env.reset()
                last = np.stack([o[a] for a in env.possible_agents])
            np.testing.assert_array_equal(obs[e], last)
    assert finished >= n_envs


def test_episode_return_is_the_mean_over_pistons():
    vec = cp.VectorPistonball(
        num_envs=2, n_pistons=10, continuous=False, random_drop=False, obs_mode="vector", max_cycles=5
    )
    vec.reset(seed=0)
    total = np.zeros((2, 10))
    rng = np.random.default_rng(0)
    for _ in range(5):
        _, rew, term, trunc, info = vec.step(rng.integers(0, 3, (2, 10)))
        total += rew
    assert trunc.all() and not term.any() and info["_episode"].all()
    np.testing.assert_allclose(info["episode"]["r"], total.mean(axis=1), rtol=1e-6)
    np.testing.assert_array_equal(info["episode"]["l"], [5, 5])


@pytest.mark.parametrize("copier", ["pickle", "deepcopy"])
def test_a_copy_is_a_fresh_env_with_the_same_arguments(copier):
    """Pickling (and deepcopy) keep the constructor arguments and build the copy
    afresh, as pistonball_v6's EzPickle: its own arrays, no episode until
    reset(), and the same games for the same seed."""
    import copy
    import pickle

    vec = cp.VectorPistonball(3, n_pistons=6, continuous=False, obs_mode="vector", max_cycles=40)
    vec.reset(seed=2)
    vec.step(np.ones((3, 6), dtype=np.int64))
    twin = pickle.loads(pickle.dumps(vec)) if copier == "pickle" else copy.deepcopy(vec)
    for attr in ("num_envs", "n_pistons", "continuous", "obs_mode", "max_cycles"):
        assert getattr(twin, attr) == getattr(vec, attr), attr
    assert twin.observation_space == vec.observation_space
    assert twin.action_space == vec.action_space
    with pytest.raises(RuntimeError, match=r"reset\(\) before step"):
        twin.step(np.ones((3, 6), dtype=np.int64))
    assert not np.shares_memory(twin.observations, vec.observations)
    a, _ = vec.reset(seed=9)
    b, _ = twin.reset(seed=9)
    np.testing.assert_array_equal(a, b)
    rng = np.random.default_rng(1)
    for _ in range(45):  # past the end of the first episodes (max_cycles 40)
        actions = rng.integers(0, 3, size=(3, 6))
        vec.step(actions)
        twin.step(actions)
        np.testing.assert_array_equal(vec.observations, twin.observations)
        np.testing.assert_array_equal(vec.rewards, twin.rewards)
        np.testing.assert_array_equal(vec.truncations, twin.truncations)
