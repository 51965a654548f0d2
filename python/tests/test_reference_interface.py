"""The package presents pistonball_v6's interface: arguments, defaults, agents, spaces."""

import inspect
import pickle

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
    env = cp.parallel_env(n_pistons=7, continuous=False, obs_mode="vector", max_cycles=30)
    env.reset(seed=5)
    copy = pickle.loads(pickle.dumps(env))
    assert copy.n_pistons == 7 and copy.max_cycles == 30 and not copy.continuous
    a, _ = env.reset(seed=8)
    b, _ = copy.reset(seed=8)
    for agent in a:
        np.testing.assert_array_equal(a[agent], b[agent])


# The attributes of pistonball_v6's raw_env that scripted policies read.
GEOMETRY = (
    "ball_radius",
    "pixels_per_position",
    "n_piston_positions",
    "piston_height",
    "piston_head_height",
    "piston_body_height",
    "piston_radius",
    "piston_width",
    "wall_width",
    "screen_width",
    "screen_height",
)


@pytest.mark.parametrize("n", [2, 20])
def test_unwrapped_geometry_is_the_references(n):
    ref = pistonball_v6.parallel_env(n_pistons=n).unwrapped
    ours = cp.parallel_env(n_pistons=n).unwrapped
    for name in GEOMETRY:
        assert getattr(ours, name) == getattr(ref, name), name
    assert ours.pistonList == ref.pistonList == []  # both empty before reset


def piston_positions(env):
    return [tuple(p.position) for p in env.unwrapped.pistonList]


def step_both(ref, ours, actions):
    ref.step(actions)
    ours.step(actions)
    assert ref.agents and ours.agents, "an episode ended; the comparison needs it running"


@pytest.mark.parametrize("continuous", [False, True])
def test_piston_list_moves_as_the_references(continuous):
    """pistonList[i].position as the reference's pymunk bodies: the same x, the
    reference's start heights, caps and moves under the same actions."""
    # No spin and no drop: the ball bounces in place on flat pistons, so the
    # episode runs through every action below.
    kwargs = dict(n_pistons=20, continuous=continuous, random_drop=False, random_rotate=False)
    ref = pistonball_v6.parallel_env(**kwargs)
    ours = cp.parallel_env(**kwargs)
    ref.reset(seed=0)
    ours.reset(seed=0)
    u = ref.unwrapped
    assert len(ours.unwrapped.pistonList) == len(u.pistonList) == 20
    lowest = u.screen_height - u.wall_width - (u.piston_height - u.piston_head_height)
    travel = u.pixels_per_position * u.n_piston_positions
    # The reference starts each piston in the lower half, on a position step.
    starts = {lowest - d for d in np.arange(0, 0.5 * travel, u.pixels_per_position)}
    for env in (ref, ours):
        xs, ys = zip(*piston_positions(env))
        assert xs == tuple(x for x, _ in piston_positions(ref))
        assert set(ys) <= starts, ys
    p = ours.unwrapped.pistonList[3]
    assert p.position.x == p.position[0] and p.position.y == p.position[1]
    assert tuple(p.velocity) == tuple(u.pistonList[3].velocity)

    def action(v):
        return np.array([v], dtype=np.float32) if continuous else int(v) + 1

    for target, v in ((lowest, -1), (lowest - travel, 1)):  # to the bottom cap, then the top
        for _ in range(20):
            step_both(ref, ours, {a: action(v) for a in ref.agents})
        assert piston_positions(ours) == piston_positions(ref)
        assert {y for _, y in piston_positions(ours)} == {target}
    rng = np.random.default_rng(3)
    for _ in range(10):
        draws = rng.uniform(-1, 1, 20) if continuous else rng.integers(-1, 2, 20)
        step_both(ref, ours, {a: action(v) for a, v in zip(ref.agents, draws)})
        np.testing.assert_allclose(piston_positions(ours), piston_positions(ref), atol=1e-3)
    np.testing.assert_array_equal(
        [y for _, y in piston_positions(ours)], ours.unwrapped.piston_y
    )
    ref.close()


@pytest.mark.parametrize("copier", ["pickle", "deepcopy"])
@pytest.mark.parametrize("make", ["parallel_env", "env", "raw_env"])
def test_a_copied_env_is_fresh_as_the_references(make, copier):
    """After a round trip through pickle (or deepcopy), both packages give a new
    environment: no cycles done, no pistons until reset, and one that plays."""
    import copy as copying

    seen = {}
    for name, module in (("reference", pistonball_v6), ("ours", cp)):
        env = getattr(module, make)(n_pistons=5, continuous=False)
        env.reset(seed=1)
        if make == "parallel_env":
            env.step({a: 2 for a in env.agents})
        else:
            env.step(2)
        copy = pickle.loads(pickle.dumps(env)) if copier == "pickle" else copying.deepcopy(env)
        u = copy.unwrapped
        seen[name] = (u.frames, u.pistonList, u.n_pistons, u.continuous)
        copy.reset(seed=2)
        if make == "parallel_env":
            copy.step({a: 1 for a in copy.agents})
        else:
            copy.step(1)
        assert len(copy.unwrapped.pistonList) == 5
    assert seen["ours"] == seen["reference"]
