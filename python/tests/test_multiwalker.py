"""cliplab_multiwalker, the drop-in for pettingzoo.sisl.multiwalker_v9.parallel_env.

PettingZoo's own conformance tests, unmodified; the reference's spaces,
names, episode ends and first observation, written out here from its source
(pettingzoo 1.27.0, sisl/multiwalker/multiwalker_base.py and multiwalker.py)
and from a run of it, so that they do not come from the implementation; bad
input; determinism; the statistics of a random policy against
`env-multiwalker rollout`; and rendering, against `env-multiwalker render`.
"""

import inspect
import json
import math
import pickle
import subprocess
from functools import partial
from types import SimpleNamespace

import numpy as np
import pytest
from gymnasium import spaces
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.test import (
    api_test,
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
    seed_test,
)

import cliplab_multiwalker as mw

# PettingZoo's tests report many problems as warnings ("Live agent was not
# given observation", ...): here every one is an error, except its advice on
# the unbounded observation space, which is the reference's (-inf, inf).
pytestmark = [
    pytest.mark.filterwarnings("error::UserWarning"),
    pytest.mark.filterwarnings("ignore:Agent's m.* observation space value is .*infinity"),
]

CONFIGS = [
    pytest.param({}, id="defaults"),
    # Walkers leave one by one: each fall ends that walker only.
    pytest.param(dict(terminate_on_fall=False), id="no-terminate-on-fall"),
    pytest.param(dict(terminate_on_fall=False, remove_on_fall=False), id="fallen-stay"),
    pytest.param(dict(n_walkers=5, shared_reward=False, max_cycles=200), id="n5-own-reward"),
    pytest.param(dict(max_cycles=50, max_cycles_truncates=True), id="truncates"),
]


# --- PettingZoo's conformance tests ------------------------------------------


@pytest.mark.parametrize("kwargs", CONFIGS)
def test_parallel_api(kwargs):
    parallel_api_test(mw.parallel_env(**kwargs), num_cycles=1000)


@pytest.mark.parametrize("kwargs", CONFIGS)
def test_aec_api(kwargs):
    api_test(mw.env(**kwargs), num_cycles=1000)


@pytest.mark.parametrize("kwargs", CONFIGS)
def test_parallel_seed(kwargs):
    parallel_seed_test(partial(mw.parallel_env, **kwargs))


@pytest.mark.parametrize("kwargs", CONFIGS)
def test_aec_seed(kwargs):
    seed_test(partial(mw.env, **kwargs))


def test_max_cycles_on_the_module():
    max_cycles_test(mw)


@pytest.mark.parametrize("kwargs", [dict(n_walkers=2), dict(n_walkers=6, terrain_length=300)])
def test_max_cycles(kwargs):
    module = SimpleNamespace(parallel_env=partial(mw.parallel_env, **kwargs), env=partial(mw.env, **kwargs))
    max_cycles_test(module)


def test_raw_env_is_the_aec_env():
    raw = mw.raw_env(n_walkers=4)
    assert isinstance(raw, AECEnv)
    assert isinstance(raw.unwrapped, mw.MultiwalkerParallelEnv)
    api_test(raw, num_cycles=200)


# --- The reference's interface -----------------------------------------------


def test_constructor_arguments_are_the_references_with_its_defaults():
    # MultiWalkerEnv.__init__'s parameters, in order, with their defaults.
    reference = [
        ("n_walkers", 3),
        ("position_noise", 1e-3),
        ("angle_noise", 1e-3),
        ("forward_reward", 1.0),
        ("terminate_reward", -100.0),
        ("fall_reward", -10.0),
        ("shared_reward", True),
        ("terminate_on_fall", True),
        ("remove_on_fall", True),
        ("terrain_length", 200),
        ("max_cycles", 500),
        ("render_mode", None),
    ]
    params = inspect.signature(mw.MultiwalkerParallelEnv).parameters
    positional = [(p.name, p.default) for p in params.values() if p.kind is p.POSITIONAL_OR_KEYWORD]
    assert positional == reference
    # The one addition is keyword only.
    extra = [(p.name, p.default) for p in params.values() if p.kind is p.KEYWORD_ONLY]
    assert extra == [("max_cycles_truncates", False)]
    env = mw.parallel_env()
    for name, value in reference[:-1]:
        assert getattr(env, name) == value, name
    assert env.render_mode is None
    assert env.local_ratio == 0  # the reference's 1 - shared_reward


@pytest.mark.parametrize("n_walkers", [1, 3, 7])
def test_spaces_and_agents_are_the_references(n_walkers):
    env = mw.parallel_env(n_walkers=n_walkers, terrain_length=300)
    assert isinstance(env, ParallelEnv)
    agents = [f"walker_{i}" for i in range(n_walkers)]
    assert env.possible_agents == agents
    assert env.agents == []  # before the first reset
    # BipedalWalker.observation_space / action_space, and MultiWalkerEnv.state_space.
    want_obs = spaces.Box(low=np.float32(-np.inf), high=np.float32(np.inf), shape=(31,), dtype=np.float32)
    want_act = spaces.Box(low=np.float32(-1), high=np.float32(1), shape=(4,), dtype=np.float32)
    want_state = spaces.Box(low=-np.float32(np.inf), high=np.float32(np.inf), shape=(n_walkers * 24 + 3,), dtype=np.float32)
    for a in agents:
        obs_space, act_space = env.observation_space(a), env.action_space(a)
        assert obs_space == want_obs and obs_space.low.dtype == np.float32
        assert act_space == want_act and act_space.low.dtype == np.float32
        np.testing.assert_array_equal(act_space.low, -np.ones(4, np.float32))
        np.testing.assert_array_equal(act_space.high, np.ones(4, np.float32))
        assert np.isneginf(obs_space.low).all() and np.isposinf(obs_space.high).all()
    # One space object per walker, as the reference makes them.
    assert len({id(env.action_space(a)) for a in agents}) == n_walkers
    assert env.state_space == want_state
    assert env.metadata["name"] == "multiwalker_v9"
    assert env.metadata["render_fps"] == 50
    assert env.metadata["is_parallelizable"] is True

    obs, infos = env.reset(seed=1)
    assert list(obs) == agents and infos == {a: {} for a in agents}
    for a in agents:
        assert obs[a].dtype == np.float32 and obs[a].shape == (31,)
        assert want_obs.contains(obs[a])
    state = env.state()
    assert state.dtype == np.float32 and state.shape == (n_walkers * 24 + 3,)
    obs, rewards, terms, truncs, infos = env.step({a: np.zeros(4, np.float32) for a in agents})
    assert all(isinstance(r, float) for r in rewards.values())
    assert infos == {a: {} for a in agents}
    assert not any(terms.values()) and not any(truncs.values())
    aec = mw.env(n_walkers=n_walkers, terrain_length=300)
    aec.reset(seed=1)
    assert aec.agent_selection == "walker_0"
    assert aec.observation_space("walker_0") == want_obs


# The reference's first observation on reset(seed=0), entries 0-23 (the
# walker's own: hull, joints, contacts, lidar), from multiwalker_v9 1.27.0.
# Entries 24-30 are noisy (numpy's ziggurat there, Box-Muller here: same law,
# other draws). Walker 2's lidar reads the seed's terrain.
REFERENCE_FIRST_OBS_SEED_0 = {
    "walker_0": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0,
                 0.1623670756816864, 0.16546237468719482, 0.44486942887306213, 0.4719877541065216,
                 0.5149420499801636, 0.580847978591919, 0.6837084293365479, 0.854149341583252,
                 0.9139646291732788, 0.8722613453865051],
    "walker_2": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0,
                 0.1623670756816864, 0.16546237468719482, 0.4115467965602875, 0.4364001154899597,
                 0.4741761386394501, 0.543524980545044, 0.6568427681922913, 0.8490200638771057,
                 1.0, 1.0],
}
# Its noise-free team entries, approximately: walker_0's right neighbour and
# the package relative to it (package lengths), walker_2's left neighbour.
REFERENCE_TEAM_SEED_0 = {"walker_0": {26: 0.339, 28: 0.340, 29: 0.0825}, "walker_2": {24: -0.340, 28: -0.341}}


def test_the_first_observation_is_the_references():
    env = mw.parallel_env()
    obs, _ = env.reset(seed=0)
    for agent, want in REFERENCE_FIRST_OBS_SEED_0.items():
        np.testing.assert_allclose(obs[agent][:24], want, rtol=0, atol=2e-5, err_msg=agent)
        for k, v in REFERENCE_TEAM_SEED_0[agent].items():
            # Noise of sd 1e-3 on top: 0.005 is 5 sd.
            assert abs(obs[agent][k] - v) < 0.005, (agent, k, obs[agent][k])
    # The reference's state() ends with the package's x, y and angle.
    np.testing.assert_allclose(env.state()[-3:], [9.333333, 6.733333, 0.0], atol=1e-4)


def test_max_cycles_ends_with_termination_as_v9():
    # multiwalker.py (v9): `if self.env.frames >= self.env.max_cycles:
    # self.terminations = all True`; truncations stay False.
    env = mw.parallel_env(max_cycles=10)
    env.reset(seed=3)
    for t in range(1, 11):
        _, _, terms, truncs, _ = env.step({a: np.zeros(4, np.float32) for a in env.agents})
        assert not any(truncs.values())
        if t < 10:
            assert not any(terms.values()), f"ended at step {t}"
    assert all(terms.values()) and env.agents == [] and env.frames == 10


def test_max_cycles_truncates_gives_v10s_truncation():
    env = mw.parallel_env(max_cycles=10, max_cycles_truncates=True)
    env.reset(seed=3)
    for _ in range(10):
        _, _, terms, truncs, _ = env.step({a: np.zeros(4, np.float32) for a in env.agents})
    assert all(truncs.values()) and not any(terms.values()) and env.agents == []


def test_without_terminate_on_fall_walkers_leave_one_by_one():
    rng = np.random.default_rng(0)
    seen_partial = False
    for seed in range(20):
        env = mw.parallel_env(terminate_on_fall=False)
        env.reset(seed=seed)
        while env.agents:
            before = list(env.agents)
            obs, rewards, terms, truncs, _ = env.step(
                {a: rng.uniform(-1, 1, 4).astype(np.float32) for a in env.agents}
            )
            # Every dict has the agents that acted, as the reference's parallel_env.
            assert list(obs) == list(rewards) == list(terms) == list(truncs) == before
            left = [a for a in before if terms[a] or truncs[a]]
            assert env.agents == ([] if len(left) == len(before) else [a for a in before if a not in left])
            if env.agents and left:
                seen_partial = True
                # A fallen walker pays fall_reward + terminate_reward (-110),
                # shared as the mean: at most about -110 / 3 for each.
                assert all(rewards[a] < -30 for a in before)
        if seen_partial:
            break
    assert seen_partial, "no walker fell alone in 20 random episodes"


def test_pickling_rebuilds_the_environment():
    env = mw.parallel_env(n_walkers=4, terrain_length=150, max_cycles=77)
    again = pickle.loads(pickle.dumps(env))
    assert (again.n_walkers, again.terrain_length, again.max_cycles) == (4, 150, 77)
    a, _ = env.reset(seed=5)
    b, _ = again.reset(seed=5)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])


# --- Bad input -----------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(n_walkers="3"), "n_walkers must be an integer, got '3'"),
        (dict(n_walkers=2.0), "n_walkers must be an integer"),
        (dict(n_walkers=True), "n_walkers must be an integer"),
        (dict(n_walkers=0), r"invalid value 0 for `n_walkers`: allowed an integer in 1..=40"),
        (dict(n_walkers=-2), r"invalid value -2 for `n_walkers`"),
        (dict(n_walkers=41), r"invalid value 41 for `n_walkers`"),
        (dict(n_walkers=40), r"invalid value 200 for `terrain_length`: allowed an integer in \d+..=100000 for n_walkers = 40"),
        (dict(terrain_length=5), r"invalid value 5 for `terrain_length`"),
        (dict(terrain_length=-1), r"invalid value -1 for `terrain_length`"),
        (dict(max_cycles=0), r"invalid value 0 for `max_cycles`"),
        (dict(max_cycles=2**40), r"invalid value 1099511627776 for `max_cycles`"),
        (dict(max_cycles=2**70), r"invalid value \d+ for `max_cycles`: out of range"),
        (dict(position_noise=-0.1), r"invalid value -0.1 for `position_noise`: allowed a finite number >= 0"),
        (dict(angle_noise=math.inf), r"invalid value inf for `angle_noise`"),
        (dict(forward_reward=math.nan), r"invalid value NaN for `forward_reward`"),
        (dict(fall_reward="-10"), "fall_reward must be a number"),
        (dict(shared_reward=1), "shared_reward must be True or False, got 1"),
        (dict(remove_on_fall=None), "remove_on_fall must be True or False"),
        (dict(max_cycles_truncates="yes"), "max_cycles_truncates must be True or False"),
        (dict(render_mode="bogus"), "render_mode 'bogus' is not supported; use None"),
    ],
)
def test_bad_arguments_are_value_errors_naming_them(kwargs, match):
    with pytest.raises(ValueError, match=match):
        mw.parallel_env(**kwargs)
    with pytest.raises(ValueError, match=match):
        mw.env(**kwargs)


def test_more_walkers_need_a_longer_terrain_in_any_order():
    env = mw.parallel_env(terrain_length=1000, n_walkers=40)
    obs, _ = env.reset(seed=0)
    assert len(obs) == 40


def test_render_without_a_mode_warns_and_returns_none():
    env = mw.parallel_env()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="without specifying any render mode"):
        assert env.render() is None


def test_an_unknown_argument_is_a_type_error():
    with pytest.raises(TypeError, match="n_pistons"):
        mw.parallel_env(n_pistons=3)


@pytest.mark.parametrize("seed, match", [(-1, r"seed must be in \[0, 2\*\*64\)"), ("0", "seed must be an integer"), (2**64, "seed must be in")])
def test_bad_seed(seed, match):
    with pytest.raises(ValueError, match=match):
        mw.parallel_env().reset(seed=seed)


@pytest.mark.parametrize(
    "action, match",
    [
        (np.array([0, 0, np.nan, 0], np.float32), "walker_1 is NaN at entry 2"),
        (np.zeros(3, np.float32), r"walker_1 has shape \(3,\); actions have shape \(4,\)"),
        (np.zeros((1, 4), np.float32), r"walker_1 has shape \(1, 4\)"),
        ("left", "walker_1 is 'left'; actions are 4 numbers"),
        (None, "walker_1 is None"),
        ([0, [1, 2], 0, 0], "walker_1 is"),
    ],
)
def test_bad_action(action, match):
    env = mw.parallel_env()
    env.reset(seed=0)
    actions = {a: np.zeros(4, np.float32) for a in env.agents}
    actions["walker_1"] = action
    # InvalidAction is a ValueError, and an AssertionError as the reference raises.
    with pytest.raises(ValueError, match=match):
        env.step(actions)
    with pytest.raises(AssertionError):
        env.step(actions)
    # Nothing moved, and the environment is still usable.
    assert env.frames == 0
    actions["walker_1"] = [0.5, -0.5, 2.0, -3.0]  # a list; out of range is clipped
    env.step(actions)
    assert env.frames == 1


def test_bad_action_dicts():
    env = mw.parallel_env()
    with pytest.raises(ValueError, match=r"reset\(\)"):
        env.step({})
    env.reset(seed=0)
    zero = np.zeros(4, np.float32)
    with pytest.raises(ValueError, match=r"no action for \['walker_2'\]"):
        env.step({"walker_0": zero, "walker_1": zero})
    with pytest.raises(ValueError, match=r"unknown agents \['walker_3'\]"):
        env.step({f"walker_{i}": zero for i in range(4)})
    with pytest.raises(TypeError, match="must be a dict"):
        env.step([zero, zero, zero])


# --- Determinism -----------------------------------------------------------------


def play(env, seed, episodes, action_seed):
    """Every array and value the environment returned over `episodes` episodes."""
    rng = np.random.default_rng(action_seed)
    out = []
    for k in range(episodes):
        obs, _ = env.reset(seed=seed if k == 0 else None)
        out.append([obs[a].copy() for a in obs] + [env.state()])
        while env.agents:
            actions = {a: rng.uniform(-1, 1, 4).astype(np.float32) for a in env.agents}
            obs, rew, term, trunc, _ = env.step(actions)
            out.append([obs[a].copy() for a in obs] + [env.state(), rew, term, trunc])
    return out


def same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert len(x) == len(y)
        for u, v in zip(x, y):
            if isinstance(u, np.ndarray):
                np.testing.assert_array_equal(u, v)  # bit for bit (no tolerance)
                assert u.tobytes() == v.tobytes()
            else:
                assert u == v


@pytest.mark.parametrize("kwargs", [dict(max_cycles=60), dict(terminate_on_fall=False, max_cycles=120)])
def test_same_seed_and_actions_give_the_same_episodes(kwargs):
    first = play(mw.parallel_env(**kwargs), seed=123, episodes=3, action_seed=5)
    again = play(mw.parallel_env(**kwargs), seed=123, episodes=3, action_seed=5)
    same(first, again)
    # The same environment object, reseeded, replays them.
    env = mw.parallel_env(**kwargs)
    play(env, seed=7, episodes=1, action_seed=1)
    same(first, play(env, seed=123, episodes=3, action_seed=5))
    # And other actions give other episodes (the comparison can fail).
    other = play(mw.parallel_env(**kwargs), seed=123, episodes=3, action_seed=6)
    with pytest.raises(AssertionError):
        same(first, other)


def test_other_seed_other_terrain():
    a, _ = mw.parallel_env().reset(seed=1)
    b, _ = mw.parallel_env().reset(seed=2)
    # Walker 2's lidar (entries 14-23) reads the terrain.
    assert not np.array_equal(a["walker_2"][14:24], b["walker_2"][14:24])


def test_reset_without_seed_goes_on_with_the_stream():
    env = mw.parallel_env()
    first, _ = env.reset(seed=9)
    second, _ = env.reset()
    assert any(not np.array_equal(first[k], second[k]) for k in first)
    again_first, _ = env.reset(seed=9)
    again_second, _ = env.reset()
    for k in first:
        np.testing.assert_array_equal(first[k], again_first[k])
        np.testing.assert_array_equal(second[k], again_second[k])


# --- Statistics against env-multiwalker rollout ------------------------------------

Z95 = 1.959963984540054


def test_random_policy_agrees_with_rollout_within_the_confidence_interval(env_multiwalker_bin):
    """`env-multiwalker rollout --policy random` draws uniform [-1, 1] actions
    from its own stream; the same law from numpy through parallel_env gives
    the same episode statistics within their intervals."""
    episodes = 100
    out = subprocess.run(
        [str(env_multiwalker_bin), "rollout", "--policy", "random", "--episodes", str(episodes),
         "--seed", "3", "--json"],
        check=True, capture_output=True, text=True, timeout=300,
    )
    ref = json.loads(out.stdout)
    assert ref["episodes"] == episodes and ref["n_walkers"] == 3

    env = mw.parallel_env()
    rng = np.random.default_rng(3)
    lengths, returns, falls = [], [], 0
    for k in range(episodes):
        env.reset(seed=1000 + k)
        total = dict.fromkeys(env.possible_agents, 0.0)
        while env.agents:
            _, rewards, _, _, _ = env.step({a: rng.uniform(-1, 1, 4).astype(np.float32) for a in env.agents})
            for a, r in rewards.items():
                total[a] += r
        lengths.append(env.frames)
        returns.append(sum(total.values()) / env.n_walkers)
        falls += any(env._core.fallen())

    def mean_se(values):
        m = sum(values) / len(values)
        sd = math.sqrt(sum((v - m) ** 2 for v in values) / (len(values) - 1))
        return m, sd / math.sqrt(len(values))

    for ours, field in ((lengths, "length"), (returns, "return_per_walker")):
        m, se = mean_se(ours)
        lo, hi = ref[field]["ci95"]
        se_ref = (hi - lo) / (2 * Z95)
        # 3.29 standard errors: a 0.1% chance of failing for two samples of one law.
        assert abs(m - ref[field]["mean"]) <= 3.29 * math.hypot(se, se_ref) + 1e-9, (field, m, ref[field])
    assert abs(falls / episodes - ref["walker_fell"]["rate"]) <= 0.15, (falls, ref["walker_fell"])


# --- Rendering -------------------------------------------------------------------

ZERO = np.zeros(4, np.float32)


def test_render_modes_are_the_references():
    # multiwalker.py's metadata (and multiwalker_base.py's).
    assert mw.parallel_env().metadata["render_modes"] == ["human", "rgb_array"]
    for mode in (None, "human", "rgb_array"):
        assert mw.parallel_env(render_mode=mode).render_mode == mode
        assert mw.env(render_mode=mode).render_mode == mode
    with pytest.raises(ValueError, match="render_mode 'ansi' is not supported; use None, 'human' or 'rgb_array'"):
        mw.parallel_env(render_mode="ansi")


@pytest.mark.parametrize("kwargs", [{}, dict(n_walkers=5, terrain_length=250)])
def test_rgb_array_is_the_references_viewport(kwargs):
    env = mw.parallel_env(render_mode="rgb_array", **kwargs)
    with pytest.raises(ValueError, match=r"call reset\(\) before render\(\)"):
        env.render()
    env.reset(seed=0)
    frame = env.render()
    # The reference's np.transpose(pixels3d(screen), (1, 0, 2)): VIEWPORT_H x VIEWPORT_W x RGB.
    assert frame.shape == (400, 600, 3) and frame.dtype == np.uint8
    assert (env.screen_height, env.screen_width) == (400, 600)
    # Mostly the reference's sky (215, 215, 255), with its ground below.
    sky = (frame == (215, 215, 255)).all(axis=2).mean()
    assert 0.4 < sky < 0.9, sky
    # Every walker's hull, filled with the reference's color1 (127, 51, 229).
    hull = (frame == (127, 51, 229)).all(axis=2).sum()
    assert hull > 100 * env.n_walkers, hull
    # A frame is the caller's: the next render does not write into it.
    kept = frame.copy()
    env.step({a: ZERO for a in env.agents})
    env.render()
    np.testing.assert_array_equal(frame, kept)


def load_png(path):
    """A PNG as an H x W x 3 uint8 array (pygame-ce, pinned in the venv, decodes it)."""
    import pygame

    return pygame.surfarray.array3d(pygame.image.load(str(path))).swapaxes(0, 1)


@pytest.mark.parametrize("seed, steps", [(0, 0), (4, 5), (2, 30), (11, 100)])
def test_rgb_array_is_env_multiwalker_renders(env_multiwalker_bin, tmp_path, seed, steps):
    """`env-multiwalker render --seed S --steps N --policy zero` draws the
    second episode of seed S's stream (as `rollout` plays it) after N zero
    steps with the sweep of a render after every step: the same frame,
    byte for byte, as parallel_env rendered after the reset and each step."""
    out = tmp_path / "frame.png"
    subprocess.run(
        [str(env_multiwalker_bin), "render", "--seed", str(seed), "--steps", str(steps),
         "--policy", "zero", "--out", str(out)],
        check=True, capture_output=True, text=True, timeout=120,
    )
    want = load_png(out)
    env = mw.parallel_env(render_mode="rgb_array")
    env.reset(seed=seed)
    env.reset()
    frame = env.render()
    for _ in range(steps):
        env.step({a: ZERO for a in env.agents})
        frame = env.render()
    assert env.frames == steps
    assert frame.shape == want.shape
    differ = int((frame != want).any(axis=2).sum())
    assert differ == 0, f"{differ} pixels differ"


def test_the_lidar_sweeps_once_per_render_call_as_the_references():
    """multiwalker_base.render: `lidar_render` is 0 after a reset and goes up
    by one (mod 100) at each call; call i draws each walker's ray i for
    i < 10, ray 19 - i for 10 <= i < 20 (`lidar[len - i - 1]`), none after."""
    env = mw.parallel_env(render_mode="rgb_array")
    env.reset(seed=6)
    # Calls 1 .. 100 on one state: the counters 1 .. 99, then 0.
    frames = [env.render() for _ in range(100)]
    by_count = {(k + 1) % 100: f for k, f in enumerate(frames)}
    no_ray = by_count[20]
    for count in range(21, 100):
        np.testing.assert_array_equal(by_count[count], no_ray, err_msg=f"call {count}")
    for count in range(0, 20):
        # Out and back: the same ray at count and 19 - count.
        np.testing.assert_array_equal(by_count[count], by_count[19 - count], err_msg=f"call {count}")
        # Rays 0 and 1 point down, under the legs drawn over them.
        if 2 <= count <= 17:
            assert (by_count[count] == (255, 0, 0)).all(axis=2).sum() > 100, f"call {count} draws no ray"
    # Rays 2 .. 9 are eight others.
    assert len({by_count[c].tobytes() for c in range(2, 10)}) == 8
    # A reset starts the sweep over, with or without a seed.
    env.reset(seed=6)
    np.testing.assert_array_equal(env.render(), frames[0])
    env.reset()
    fresh = mw.parallel_env(render_mode="rgb_array")
    fresh.reset(seed=6)
    fresh.reset()
    for _ in range(3):
        np.testing.assert_array_equal(env.render(), fresh.render())


def test_same_seed_and_actions_give_the_same_frames():
    def frames(action_seed):
        env = mw.parallel_env(render_mode="rgb_array", max_cycles=80)
        rng = np.random.default_rng(action_seed)
        env.reset(seed=21)
        out = [env.render()]
        while env.agents:
            env.step({a: rng.uniform(-1, 1, 4).astype(np.float32) for a in env.agents})
            out.append(env.render())
        return out

    first, again = frames(3), frames(3)
    assert len(first) == len(again) > 1
    for x, y in zip(first, again):
        assert x.tobytes() == y.tobytes()
    other = frames(4)
    assert any(x.tobytes() != y.tobytes() for x, y in zip(first, other))


@pytest.mark.parametrize("kwargs", [{}, dict(n_walkers=2, terminate_on_fall=False)])
def test_render(kwargs):
    # PettingZoo's render_test: every mode of metadata["render_modes"] on the
    # AEC env (human in pygame's dummy video driver, set by conftest.py).
    render_test(partial(mw.env, **kwargs))


def test_human_mode_shows_each_step_in_a_window():
    import pygame

    env = mw.parallel_env(render_mode="human")
    env.reset(seed=0)
    assert pygame.display.get_init() and pygame.display.get_surface().get_size() == (600, 400)
    assert env.render() is None
    env.step({a: ZERO for a in env.agents})
    shown = pygame.surfarray.array3d(pygame.display.get_surface()).swapaxes(0, 1)
    # The window shows the frame of the step: the rgb_array one (after the
    # same number of renders: the reset's, the call above and the step's).
    ref = mw.parallel_env(render_mode="rgb_array")
    ref.reset(seed=0)
    ref.render(), ref.render()
    ref.step({a: ZERO for a in ref.agents})
    np.testing.assert_array_equal(shown, ref.render())
    env.close()
    assert not pygame.display.get_init()
    env.close()  # twice is fine
