"""multiwalker_v9 as a PettingZoo ParallelEnv, on cliplab's rapier2d port."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle
from pettingzoo import ParallelEnv
from pettingzoo.utils import parallel_to_aec, wrappers

from cliplab_pistonball import _core
from cliplab_pistonball._window import FrameRenderer

from ._config import DEFAULTS, InvalidAction, InvalidArgument, actions_to_f32, check_seed, core_args

# multiwalker_base.py's FPS (its metadata's render_fps).
FPS = 50
# The walker's own observation entries (the reference's get_observation):
# what state() keeps of each walker, before the 7 noisy team entries.
WALKER_OBS = 24


class MultiwalkerParallelEnv(ParallelEnv, EzPickle):
    """PettingZoo's multiwalker_v9, with the same constructor arguments and defaults.

    Differences from the reference (python/README.md lists them):

    * The physics is rapier2d's, not Box2D's: the terrain, seeding, reset push
      and first observation are the reference's; trajectories are not.
    * ``render_mode="rgb_array"``: ``render()`` gives the reference's 400 x 600
      x 3 uint8 frame (its scene, viewport, colours and lidar sweep), drawn by
      env_multiwalker's software renderer with hard edges where pygame's are
      anti-aliased. ``"human"`` shows that frame in a pygame window (pygame-ce,
      the ``human`` extra), after each reset and step.
    * ``max_cycles_truncates`` (keyword only, default False): with True the
      cap ends an episode as a truncation (as multiwalker_v10 does) instead of
      v9's termination.
    * Actions out of [-1, 1] are clipped without the reference's warning (the
      AEC ``env()`` keeps the reference's ClipOutOfBoundsWrapper, and its warning).
    """

    metadata = {
        "render_modes": ["human", "rgb_array"],
        "name": "multiwalker_v9",
        "is_parallelizable": True,
        "render_fps": FPS,
    }

    def __init__(
        self,
        n_walkers=3,
        position_noise=1e-3,
        angle_noise=1e-3,
        forward_reward=1.0,
        terminate_reward=-100.0,
        fall_reward=-10.0,
        shared_reward=True,
        terminate_on_fall=True,
        remove_on_fall=True,
        terrain_length=200,
        max_cycles=500,
        render_mode=None,
        *,
        max_cycles_truncates=False,
    ):
        args = dict(
            n_walkers=n_walkers,
            position_noise=position_noise,
            angle_noise=angle_noise,
            forward_reward=forward_reward,
            terminate_reward=terminate_reward,
            fall_reward=fall_reward,
            shared_reward=shared_reward,
            terminate_on_fall=terminate_on_fall,
            remove_on_fall=remove_on_fall,
            terrain_length=terrain_length,
            max_cycles=max_cycles,
            max_cycles_truncates=max_cycles_truncates,
        )
        assert list(args) == list(DEFAULTS)
        EzPickle.__init__(self, render_mode=render_mode, **args)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InvalidArgument(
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
        self._core = _core.MultiwalkerCore(core_args(**args))
        self.render_mode = render_mode
        for name, value in core_args(**args).items():
            setattr(self, name, value)
        # The reference's attribute for shared_reward.
        self.local_ratio = 1 - self.shared_reward
        n = self.n_walkers

        self.possible_agents = [f"walker_{i}" for i in range(n)]
        self.agents = []
        self.agent_name_mapping = {a: i for i, a in enumerate(self.possible_agents)}
        self._agent_set = frozenset(self.possible_agents)
        # One space object per agent, as the reference builds them (each
        # walker's own Box), with its bounds and dtype.
        self.observation_spaces = {
            a: spaces.Box(low=np.float32(-np.inf), high=np.float32(np.inf), shape=(31,), dtype=np.float32)
            for a in self.possible_agents
        }
        self.action_spaces = {
            a: spaces.Box(low=np.float32(-1), high=np.float32(1), shape=(4,), dtype=np.float32)
            for a in self.possible_agents
        }
        self.state_space = spaces.Box(
            low=-np.float32(np.inf), high=+np.float32(np.inf), shape=(n * WALKER_OBS + 3,), dtype=np.float32
        )
        self.screen_height, self.screen_width = self._core.frame_size
        self._obs = None
        self._seeded = False
        self._window = FrameRenderer(render_mode, self.screen_width, self.screen_height, "Multiwalker")

    def observation_space(self, agent):
        return self.observation_spaces[agent]

    def action_space(self, agent):
        return self.action_spaces[agent]

    def _observations(self, flat, agents):
        self._obs = flat.reshape(self.n_walkers, 31)
        return {a: self._obs[self.agent_name_mapping[a]] for a in agents}

    def reset(self, seed=None, options=None):
        """Starts an episode. ``reset(seed=s)`` is the reference's: the same
        terrain, reset push and first observation as multiwalker_v9's
        ``reset(seed=s)``; ``reset()`` goes on to the next episode of the stream."""
        if seed is not None or not self._seeded:
            flat = self._core.reset(check_seed(seed))
            self._seeded = True
        else:
            flat = self._core.reset(None)
        self.agents = self.possible_agents[:]
        observations = self._observations(flat, self.agents)
        infos = {a: {} for a in self.agents}
        if self.render_mode == "human":
            self.render()
        return observations, infos

    def step(self, actions):
        agents = self.agents
        try:
            keys = actions.keys()
        except AttributeError:
            raise TypeError(f"actions must be a dict {{agent: action}}, got {type(actions).__name__}") from None
        if not agents:
            if not self._seeded:
                raise ValueError("call reset() before step()")
            if keys:
                raise InvalidAction(
                    f"actions for {sorted(keys)} but every agent is done: the episode is over, call reset()"
                )
            return {}, {}, {}, {}, {}
        if keys != set(agents):
            self._refuse_keys(actions)
        flat_actions = actions_to_f32(actions, agents, self.n_walkers, self.agent_name_mapping)
        try:
            flat, rewards, terminated, truncated, done = self._core.step(flat_actions)
        except ValueError as err:
            if str(err).startswith("the action"):  # the Rust side names the bad action
                raise InvalidAction(str(err)) from None
            raise
        observations = self._observations(flat, agents)
        rewards = rewards.tolist()
        index = self.agent_name_mapping
        rewards = {a: rewards[index[a]] for a in agents}
        ended = terminated or truncated
        terminations = {a: terminated or done[index[a]] for a in agents}
        # A truncation leaves done only the walkers that fell on this step.
        truncations = {a: truncated and not done[index[a]] for a in agents}
        infos = {a: {} for a in agents}
        self.agents = [] if ended else [a for a in agents if not done[index[a]]]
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
        extra = [k for k in actions if k not in self.agents]
        if extra:
            raise InvalidAction(f"actions for {extra}, which are done; give actions only for env.agents")
        missing = [a for a in self.agents if a not in actions]
        raise InvalidAction(f"no action for {missing}; give one action for every agent in env.agents")

    def render(self):
        """The present frame (``rgb_array``: 400 x 600 x 3 uint8), as the
        reference's: each call moves its lidar sweep on (one ray per walker on
        20 of every 100 calls since the reset)."""
        return self._window.render(self._core.render)

    def state(self):
        """The reference's global state (``n_walkers * 24 + 3`` float32): each
        walker's own 24 observation entries, then the package's x, y and angle.
        A walker that is done gives zeros (the reference's would crash on a
        removed walker)."""
        if self._obs is None:
            raise AssertionError("reset() needs to be called before state.")
        walkers = self._obs[:, :WALKER_OBS].reshape(-1)
        package = np.array(self._core.package_pose())
        return np.concatenate((walkers, package)).astype(np.float32)

    def close(self):
        self._window.close()

    @property
    def frames(self):
        """Steps done in this episode (0 before the first reset, as the reference)."""
        return self._core.frames

    def __str__(self):
        return self.metadata["name"]


def parallel_env(**kwargs):
    """multiwalker_v9.parallel_env: the ParallelEnv (natively parallel here)."""
    return MultiwalkerParallelEnv(**kwargs)


def raw_env(**kwargs):
    """multiwalker_v9.raw_env: the AEC environment, through PettingZoo's parallel_to_aec."""
    return parallel_to_aec(parallel_env(**kwargs))


def env(**kwargs):
    """multiwalker_v9.env: raw_env with the reference's wrappers (clip actions
    to the action space, enforce call order)."""
    aec = raw_env(**kwargs)
    aec = wrappers.ClipOutOfBoundsWrapper(aec)
    return wrappers.OrderEnforcingWrapper(aec)
