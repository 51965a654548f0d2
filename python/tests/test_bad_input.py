"""Bad input from Python: a clear exception naming the problem, never a crash.

A Rust panic reaching Python would be pyo3's PanicException, which derives
from BaseException: none of these pytest.raises would catch it, so it fails
the test.
"""

import math

import numpy as np
import pytest

import cliplab_pistonball as cp


def started(**kwargs):
    env = cp.parallel_env(obs_mode="vector", **kwargs)
    env.reset(seed=0)
    return env


@pytest.mark.parametrize(
    "action, match",
    [
        (3, "piston_4 is 3; discrete actions are 0"),
        (-1, "piston_4 is -1"),
        (1.0, "piston_4 is 1.0; discrete actions are the integers"),
        ("up", "piston_4 is 'up'"),
        (None, "piston_4 is None"),
        (np.array([1]), "piston_4"),
        (2**40, "piston_4 is 1099511627776"),
    ],
)
def test_bad_discrete_action(action, match):
    env = started(continuous=False)
    actions = {a: 1 for a in env.agents}
    actions["piston_4"] = action
    # InvalidAction is a ValueError, and an AssertionError as the reference raises.
    with pytest.raises(ValueError, match=match):
        env.step(actions)
    with pytest.raises(AssertionError):
        env.step(actions)
    # The environment is still usable.
    actions["piston_4"] = np.int64(2)
    env.step(actions)


@pytest.mark.parametrize(
    "action, match",
    [
        (np.array([np.nan], dtype=np.float32), "piston_2 is NaN"),
        ("down", "piston_2 is 'down'"),
        (np.zeros(2, dtype=np.float32), r"piston_2 has shape \(2,\)"),
        (None, "piston_2 is None"),
    ],
)
def test_bad_continuous_action(action, match):
    env = started(continuous=True)
    actions = {a: np.zeros(1, dtype=np.float32) for a in env.agents}
    actions["piston_2"] = action
    with pytest.raises(cp.InvalidAction, match=match):
        env.step(actions)


def test_continuous_actions_are_clipped_as_in_the_reference():
    a = started(continuous=True, random_drop=False, random_rotate=False)
    b = started(continuous=True, random_drop=False, random_rotate=False)
    for _ in range(5):
        out_a = a.step({x: np.array([5.0], dtype=np.float32) for x in a.agents})
        out_b = b.step({x: np.array([1.0], dtype=np.float32) for x in b.agents})
        for agent in a.possible_agents:
            np.testing.assert_array_equal(out_a[0][agent], out_b[0][agent])
        assert out_a[1] == out_b[1]
    # A plain number is taken as well as a (1,) array.
    a.step({x: -math.inf for x in a.agents})


def test_missing_and_unknown_agents():
    env = started(continuous=False)
    actions = {a: 1 for a in env.agents}
    del actions["piston_7"]
    with pytest.raises(ValueError, match=r"no action for \['piston_7'\]"):
        env.step(actions)
    actions["piston_7"] = 1
    actions["piston_99"] = 1
    with pytest.raises(ValueError, match=r"unknown agents \['piston_99'\]"):
        env.step(actions)
    with pytest.raises(TypeError, match="actions must be a dict"):
        env.step([1] * 20)


def test_action_for_a_done_agent():
    env = started(continuous=False, max_cycles=2)
    for _ in range(2):
        _, _, _, truncated, _ = env.step({a: 1 for a in env.agents})
    assert all(truncated.values()) and env.agents == []
    with pytest.raises(ValueError, match="every agent is done: the episode is over, call reset"):
        env.step({"piston_0": 1})
    # With no actions, as PettingZoo's conversions do: nothing happens.
    assert env.step({}) == ({}, {}, {}, {}, {})


def test_aec_action_for_a_done_agent_raises_as_pettingzoo_does():
    aec = cp.env(continuous=False, max_cycles=1, obs_mode="vector")
    aec.reset(seed=0)
    for _ in range(aec.num_agents):
        aec.step(1)
    assert all(aec.truncations.values())
    # PettingZoo's own rule (AECEnv): a done agent's only action is None.
    # (PettingZoo's parallel_to_aec has already dropped the agent's pending
    # action when it raises, so this AEC environment is not stepped further.)
    with pytest.raises((AssertionError, ValueError)):
        aec.step(1)


def test_aec_bad_action_raises_as_the_reference():
    aec = cp.env(continuous=False, obs_mode="vector")
    aec.reset(seed=0)
    with pytest.raises(AssertionError, match="action is not in action space"):
        aec.step(7)


def test_step_before_reset():
    env = cp.parallel_env(obs_mode="vector")
    with pytest.raises(ValueError, match="reset"):
        env.step({a: np.zeros(1) for a in env.possible_agents})
    with pytest.raises(ValueError, match="reset"):
        env.state()


@pytest.mark.parametrize("make", [cp.parallel_env, cp.env, cp.raw_env, cp.VectorPistonball])
def test_unknown_keyword(make):
    with pytest.raises(TypeError, match="unexpected keyword argument 'n_piston'"):
        make(n_piston=20)


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        (dict(n_pistons=1), ValueError, r"invalid value 1 for `n_pistons`: allowed an integer in 2..=64"),
        (dict(n_pistons=0), ValueError, "n_pistons"),
        (dict(n_pistons=65), ValueError, "n_pistons"),
        (dict(n_pistons=-3), ValueError, "n_pistons"),
        (dict(n_pistons=2.5), TypeError, "n_pistons must be an integer"),
        (dict(n_pistons=True), TypeError, "n_pistons must be an integer"),
        (dict(max_cycles=0), ValueError, "max_cycles"),
        (dict(max_cycles=-1), ValueError, "max_cycles"),
        (dict(n_pistons=2**70), ValueError, "invalid value 1180591620717411303424 for `n_pistons`: out of range"),
        (dict(max_cycles=-(2**70)), ValueError, "max_cycles"),
        (dict(ball_mass=-1.0), ValueError, "ball_mass"),
        (dict(ball_friction=math.nan), ValueError, "ball_friction"),
        (dict(time_penalty=math.inf), ValueError, "time_penalty"),
        (dict(time_penalty="-0.1"), TypeError, "time_penalty must be a number"),
        (dict(continuous="yes"), TypeError, "continuous must be True or False"),
        (dict(obs_mode="rgb"), ValueError, "obs_mode"),
        (dict(obs_mode=3), TypeError, "obs_mode must be a string"),
        (dict(render_mode="ansi"), ValueError, "render_mode 'ansi' is not supported"),
    ],
)
def test_bad_constructor_argument(kwargs, error, match):
    with pytest.raises(error, match=match):
        cp.parallel_env(**kwargs)
    if "render_mode" not in kwargs:
        with pytest.raises(error, match=match):
            cp.VectorPistonball(num_envs=2, **kwargs)


@pytest.mark.parametrize(
    "seed, error", [(-1, ValueError), (2**64, ValueError), ("7", TypeError), (1.5, TypeError)]
)
def test_bad_seed(seed, error):
    env = cp.parallel_env(obs_mode="vector")
    with pytest.raises(error, match="seed"):
        env.reset(seed=seed)
    vec = cp.VectorPistonball(num_envs=2, obs_mode="vector")
    with pytest.raises(error, match="seed"):
        vec.reset(seed=seed)


def test_largest_seed_is_taken():
    env = cp.parallel_env(obs_mode="vector")
    env.reset(seed=2**64 - 1)


def test_vector_bad_input():
    with pytest.raises(ValueError, match="num_envs"):
        cp.VectorPistonball(num_envs=0)
    with pytest.raises(TypeError, match="num_envs"):
        cp.VectorPistonball(num_envs=2.0)
    vec = cp.VectorPistonball(num_envs=3, n_pistons=4, continuous=False, obs_mode="vector")
    with pytest.raises(RuntimeError, match="reset"):
        vec.step(np.ones((3, 4), dtype=np.int64))
    vec.reset(seed=1)
    with pytest.raises(ValueError, match=r"shape \(3, 4\)"):
        vec.step(np.ones((4, 3), dtype=np.int64))
    with pytest.raises(ValueError, match="integers"):
        vec.step(np.ones((3, 4)))
    bad = np.ones((3, 4), dtype=np.int64)
    bad[2, 1] = 3
    with pytest.raises(ValueError, match="environment 2, piston_1 is 3"):
        vec.step(bad)
    with pytest.raises(IndexError):
        vec.ball(3)
    # A read-only buffer is refused, not written through.
    vec.observations.base.flags.writeable = False
    with pytest.raises(ValueError, match="cannot write the observation array"):
        vec.step(np.ones((3, 4), dtype=np.int64))
    vec.observations.base.flags.writeable = True
    vec.step(np.ones((3, 4), dtype=np.int64))

    cont = cp.VectorPistonball(num_envs=2, n_pistons=3, continuous=True, obs_mode="vector")
    cont.reset(seed=0)
    acts = np.zeros((2, 3), dtype=np.float32)
    acts[1, 2] = np.nan
    with pytest.raises(ValueError, match="environment 1, piston_2 is NaN"):
        cont.step(acts)
    cont.step(np.zeros((2, 3, 1)))
