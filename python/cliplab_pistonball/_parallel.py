"""pistonball_v6 as a PettingZoo ParallelEnv, on cliplab's Rust port."""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle
from pettingzoo import ParallelEnv
from pettingzoo.utils import parallel_to_aec, wrappers

from . import _core
from ._window import FrameRenderer
from ._config import (
    InvalidAction,
    action_space,
    actions_to_f32,
    check_seed,
    core_args,
    observation_space,
    takes_environment_arguments,
)

FPS = 20


# pistonball_v6's geometry, in px, under the reference's attribute names
# (scripted policies read them from env.unwrapped). env_pistonball's game.rs
# uses the same values; test_reference_interface checks each against the
# real pistonball_v6.
REFERENCE_GEOMETRY = dict(
    wall_width=40,
    piston_width=40,
    piston_height=40,
    piston_head_height=11,
    piston_body_height=23,
    piston_radius=5,
    ball_radius=40,
    pixels_per_position=4,
    n_piston_positions=16,
)


class Vec2d(NamedTuple):
    """A point or vector as pymunk's Vec2d: ``v.x``, ``v.y``, ``v[0]``, ``v[1]``."""

    x: float
    y: float


class Ball(NamedTuple):
    """The ball's state, named as pymunk's Body (screen pixels, y down)."""

    position: Vec2d
    velocity: Vec2d
    angle: float
    angular_velocity: float


class Piston:
    """One entry of ``env.unwrapped.pistonList``, read as the reference's pymunk
    Body: ``position`` is the body point (x = 45 + 40 i, the capsule's left
    end; y, with the top surface 5 px above). A live view: it reads the
    current episode's state on every access. ``velocity`` is zero, as the
    reference's, whose kinematic pistons are moved by setting their position.
    """

    __slots__ = ("_core", "_index")
    velocity = Vec2d(0.0, 0.0)

    def __init__(self, core, index):
        self._core = core
        self._index = index

    @property
    def position(self):
        x, y = self._core.piston_positions()[self._index]
        return Vec2d(x, y)

    def __repr__(self):
        return f"Piston({self._index}, position={tuple(self.position)})"


class PistonballParallelEnv(ParallelEnv, EzPickle):
    """PettingZoo's pistonball_v6, with the same constructor arguments and defaults.

    Differences from the reference, all documented in the README:

    * ``obs_mode``: ``"pixels"`` (the reference's 457 x 120 x 3 uint8 crop),
      ``"pixels64"`` (the paper's 4 stacked 64 x 64 grey frames, 4 x 64 x 64)
      ``"vector"`` (15 float32 features per piston) or ``"local"`` (13 float32
      features: what the piston's 120-px crop shows).
    * Observations are always up to date. (The reference paints its screen
      only when ``render_mode`` is set, so with ``render_mode=None`` its pixel
      observations never show the ball.)
    * The physics is a Rust copy of Chipmunk's step for the one ball: replayed
      reference episodes match to rounding for the first cycles; the order in
      which Chipmunk lists two contacts is approximated, so paths can part later.
    """

    metadata = {
        "render_modes": ["human", "rgb_array"],
        "name": "pistonball_v6",
        "is_parallelizable": True,
        "render_fps": FPS,
    }

    @takes_environment_arguments()
    def __init__(self, render_mode=None, **args):
        EzPickle.__init__(self, render_mode=render_mode, **args)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode {render_mode!r} is not supported; use None, "
                + " or ".join(repr(m) for m in self.metadata["render_modes"])
            )
        if render_mode == "human":
            try:
                import pygame  # noqa: F401
            except ImportError as e:
                raise ImportError(
                    "render_mode='human' opens a pygame window: pip install pygame-ce "
                    "(or use render_mode='rgb_array')"
                ) from e
        self._core = _core.Core(core_args(**args))
        self.render_mode = render_mode
        self.n_pistons = self._core.n_pistons
        self.continuous = bool(args["continuous"])
        self.obs_mode = self._core.obs_mode
        # Read at construction, like the reference's parallel_env (setting it
        # afterwards, as PettingZoo's parallel_api_test does, changes nothing).
        self.max_cycles = int(args["max_cycles"])

        self.possible_agents = [f"piston_{i}" for i in range(self.n_pistons)]
        self.agents = []
        self.agent_name_mapping = {a: i for i, a in enumerate(self.possible_agents)}
        self._agent_set = frozenset(self.possible_agents)
        obs_space = observation_space(self._core)
        act_space = action_space(self.continuous)
        # One space object shared by all agents, as the reference does.
        self.observation_spaces = dict.fromkeys(self.possible_agents, obs_space)
        self.action_spaces = dict.fromkeys(self.possible_agents, act_space)
        self._obs_dtype = obs_space.dtype
        self._obs_batch_shape = (self.n_pistons, *obs_space.shape)

        height, width = self._core.frame_size
        self.screen_height, self.screen_width = height, width
        self.state_space = spaces.Box(low=0, high=255, shape=(height, width, 3), dtype=np.uint8)
        # The reference's geometry, for scripted policies written against it.
        for name, value in REFERENCE_GEOMETRY.items():
            setattr(self, name, value)
        self._pistons = [Piston(self._core, i) for i in range(self.n_pistons)]

        self._seeded = False
        self._window = FrameRenderer(render_mode, self.screen_width, self.screen_height, "Pistonball")

    def observation_space(self, agent):
        return self.observation_spaces[agent]

    def action_space(self, agent):
        return self.action_spaces[agent]

    def _observations(self, flat):
        batch = flat.view(self._obs_dtype).reshape(self._obs_batch_shape)
        return dict(zip(self.possible_agents, batch))

    def reset(self, seed=None, options=None):
        """Starts an episode. ``reset(seed=s)`` starts the episodes of seed s's
        stream (the first is ``env-pistonball rollout --seed s``'s first);
        ``reset()`` goes on to the next episode of the stream."""
        if seed is not None or not self._seeded:
            flat = self._core.reset(check_seed(seed))
            self._seeded = True
        else:
            flat = self._core.reset(None)
        self.agents = self.possible_agents[:]
        observations = self._observations(flat)
        infos = {a: {} for a in self.agents}
        if self.render_mode == "human":
            self.render()
        return observations, infos

    def step(self, actions):
        agents = self.agents
        try:
            keys = actions.keys()
        except AttributeError:
            raise TypeError(
                f"actions must be a dict {{agent: action}}, got {type(actions).__name__}"
            ) from None
        if not agents:
            if not self._seeded:
                raise ValueError("call reset() before step()")
            if keys:
                raise InvalidAction(
                    f"actions for {sorted(keys)} but every agent is done: the episode is "
                    "over, call reset()"
                )
            return {}, {}, {}, {}, {}
        if keys != self._agent_set:
            self._refuse_keys(actions)
        values = [actions[a] for a in agents]
        try:
            flat, rewards, terminated, truncated = self._core.step(
                actions_to_f32(values, self.continuous, self.n_pistons)
            )
        except ValueError as err:
            if str(err).startswith("the action"):  # the Rust side names the bad action
                raise InvalidAction(str(err)) from None
            raise
        observations = self._observations(flat)
        rewards = dict(zip(agents, rewards.tolist()))
        terminations = dict.fromkeys(agents, terminated)
        truncations = dict.fromkeys(agents, truncated)
        infos = {a: {} for a in agents}
        if terminated or truncated:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminations, truncations, infos

    def _refuse_keys(self, actions: Mapping):
        unknown = [k for k in actions if k not in self._agent_set]
        if unknown:
            raise InvalidAction(
                f"actions for unknown agents {unknown}; the agents are "
                f"{self.possible_agents[0]} ... {self.possible_agents[-1]}"
            )
        missing = [a for a in self.agents if a not in actions]
        raise InvalidAction(
            f"no action for {missing}; give one action for every agent in env.agents"
        )

    def render(self):
        return self._window.render(self._core.render)

    def state(self):
        """The full frame (H x W x 3 uint8) the pixel observations are cropped from."""
        return self._core.state().reshape(self.screen_height, self.screen_width, 3)

    def close(self):
        self._window.close()

    @property
    def ball(self):
        """The ball now: ``env.unwrapped.ball.position[0]`` as in the reference."""
        x, y, vx, vy, angle, angvel = self._core.ball()
        return Ball(Vec2d(x, y), Vec2d(vx, vy), angle, angvel)

    @property
    def pistonList(self):  # noqa: N802 (the reference's name)
        """The pistons (``Piston``), left to right; empty before the first
        reset, as the reference's."""
        return list(self._pistons) if self._seeded else []

    @property
    def piston_y(self):
        """Each piston's body y in screen pixels (its top surface is y - 5)."""
        return self._core.piston_y()

    @property
    def frames(self):
        """Cycles done in this episode (0 before the first reset, as the reference)."""
        return self._core.frames

    def __str__(self):
        return self.metadata["name"]


def parallel_env(**kwargs):
    """pistonball_v6.parallel_env: the ParallelEnv (natively parallel here)."""
    return PistonballParallelEnv(**kwargs)


def raw_env(**kwargs):
    """pistonball_v6.raw_env: the AEC environment, through PettingZoo's parallel_to_aec."""
    return parallel_to_aec(parallel_env(**kwargs))


def env(**kwargs):
    """pistonball_v6.env: raw_env with the reference's wrappers (clip continuous
    actions, assert discrete ones are in the action space, enforce call order)."""
    aec = raw_env(**kwargs)
    if aec.unwrapped.continuous:
        aec = wrappers.ClipOutOfBoundsWrapper(aec)
    else:
        aec = wrappers.AssertOutOfBoundsWrapper(aec)
    return wrappers.OrderEnforcingWrapper(aec)
