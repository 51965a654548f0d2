"""The package presents pistonball_v6's interface: arguments, defaults, agents, spaces."""

import inspect

import numpy as np
import pytest
from pettingzoo.butterfly import pistonball_v6

import cliplab_pistonball as cp


def test_constructor_arguments_and_defaults_are_the_references():
    ours = inspect.signature(cp.PistonballParallelEnv.__init__).parameters
    ref = inspect.signature(pistonball_v6.raw_env.__init__).parameters
    for name, p in ref.items():
        assert name in ours, f"missing argument {name}"
        assert ours[name].default == p.default, name
    assert set(ours) - set(ref) == {"obs_mode"}
    assert ours["obs_mode"].default == "pixels"


@pytest.mark.parametrize("n", [2, 15, 20])
@pytest.mark.parametrize("continuous", [False, True])
def test_agents_spaces_and_metadata_match(n, continuous):
    ref = pistonball_v6.parallel_env(n_pistons=n, continuous=continuous)
    ours = cp.parallel_env(n_pistons=n, continuous=continuous)
    assert ours.possible_agents == ref.possible_agents
    for agent in ref.possible_agents:
        assert ours.observation_space(agent) == ref.observation_space(agent)
        assert ours.action_space(agent) == ref.action_space(agent)
    assert ours.state_space == ref.state_space
    for key in ("render_modes", "name", "is_parallelizable", "render_fps"):
        assert ours.metadata[key] == ref.unwrapped.metadata[key], key
    ref_obs, _ = ref.reset(seed=0)
    obs, infos = ours.reset(seed=0)
    assert ours.agents == ref.agents
    assert infos == {a: {} for a in ours.agents}
    for agent in ours.agents:
        assert obs[agent].shape == ref_obs[agent].shape
        assert obs[agent].dtype == ref_obs[agent].dtype
    assert ours.state().shape == ref.state().shape
    ref.close()


def test_rgb_array_render_is_the_full_frame():
    env = cp.parallel_env(n_pistons=15, render_mode="rgb_array")
    env.reset(seed=3)
    frame = env.render()
    assert frame.shape == (560, 80 + 40 * 15, 3) and frame.dtype == np.uint8
    # The frame the pixel observations are cropped from: piston i's crop is
    # columns 40 i .. 40 i + 120, rows 40 .. 497.
    obs, *_ = env.step({a: 1 for a in env.agents})
    state = env.state()
    for i, agent in enumerate(env.possible_agents):
        np.testing.assert_array_equal(obs[agent], state[40:497, 40 * i : 40 * i + 120])


def test_render_without_mode_warns_and_returns_none():
    env = cp.parallel_env()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render method without specifying any render mode"):
        assert env.render() is None


def test_scripted_policies_see_the_ball_as_in_the_reference():
    env = cp.parallel_env(n_pistons=20, random_drop=False)
    env.reset(seed=0)
    u = env.unwrapped
    x, y = u.ball.position
    # The reference's start without random drop: (W - 110, 410).
    assert (x, y) == (80 + 40 * 20 - 110, 410)
    assert u.ball.velocity == (0, 0) and u.ball.angle == 0
    assert u.wall_width == 40 and u.piston_width == 40
    assert [u.agent_name_mapping[a] for a in env.possible_agents] == list(range(20))


def test_pickles_like_the_reference():
    """EzPickle, as pistonball_v6: a copy is a fresh environment with the same arguments
    (what multiprocessing vector wrappers rely on)."""
    import pickle

    env = cp.parallel_env(n_pistons=7, continuous=False, obs_mode="vector", max_cycles=30)
    env.reset(seed=5)
    copy = pickle.loads(pickle.dumps(env))
    assert copy.n_pistons == 7 and copy.max_cycles == 30 and not copy.continuous
    a, _ = env.reset(seed=8)
    b, _ = copy.reset(seed=8)
    for agent in a:
        np.testing.assert_array_equal(a[agent], b[agent])
