"""Many Pistonball environments stepped together, into numpy arrays in place."""

from __future__ import annotations

import numbers

import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from . import _core
from ._config import (
    InvalidAction,
    action_space,
    check_seed,
    core_args,
    observation_space,
    takes_environment_arguments,
)


class VectorPistonball(EzPickle):
    """``num_envs`` Pistonball environments stepped together, on one thread.

    Arrays (all owned by this object and written in place by every
    ``reset``/``step``; copy what you keep):

    * ``observations``: ``(num_envs, n_pistons, *obs_shape)``
    * ``rewards``: ``(num_envs, n_pistons)`` float32
    * ``terminations``, ``truncations``: ``(num_envs,)`` bool (all pistons of
      an environment end an episode together)

    ``step(actions)`` takes ``(num_envs, n_pistons)`` actions (integers 0, 1, 2
    when discrete; numbers clipped to [-1, 1] when continuous, also as
    ``(num_envs, n_pistons, 1)``) and returns ``(observations, rewards,
    terminations, truncations, infos)``. A finished environment resets
    automatically: ``observations`` holds the first observation of its next
    episode and ``infos["final_observation"][e]`` the last of the one that
    ended, where ``infos["_final_observation"][e]`` is True; there also
    ``infos["episode"]`` holds its return (``"r"``, mean over pistons),
    length (``"l"``) and ``"success"``.

    ``reset(seed=s)`` restarts environment e on the stream of seed ``s + e``;
    ``reset()`` moves every environment on to the next episode of its stream.

    ``pickle`` (and ``copy.deepcopy``) give a new environment built from the
    same constructor arguments, as pistonball_v6's EzPickle does: not its
    episodes or seed, so copies sent to worker processes do not replay one
    another; seed each with ``reset(seed=...)``.
    """

    metadata = {"name": "pistonball_v6", "render_fps": 20, "autoreset_mode": "same-step"}

    @takes_environment_arguments(keyword_only=True)
    def __init__(self, num_envs=8, **kwargs):
        # Pickling keeps these arguments only and builds the copy afresh
        # (gymnasium's EzPickle, as parallel_env and pistonball_v6 do): its
        # own arrays, a new seed, reset() needed before step().
        EzPickle.__init__(self, num_envs, **kwargs)
        if isinstance(num_envs, (bool, np.bool_)) or not isinstance(num_envs, numbers.Integral):
            raise TypeError(f"num_envs must be an integer, got {num_envs!r}")
        args = core_args(**kwargs)
        self._core = _core.VecCore(int(num_envs), check_seed(None), args)
        self._seeded = False
        self.num_envs = self._core.num_envs
        self.n_pistons = self._core.n_pistons
        self.continuous = bool(kwargs["continuous"])
        self.obs_mode = self._core.obs_mode
        self.max_cycles = int(kwargs["max_cycles"])
        self.possible_agents = [f"piston_{i}" for i in range(self.n_pistons)]

        self.single_observation_space = observation_space(self._core)
        self.single_action_space = action_space(self.continuous)
        e, n = self.num_envs, self.n_pistons
        obs = self.single_observation_space
        self.observation_space = spaces.Box(
            low=np.broadcast_to(obs.low, (e, n, *obs.shape)),
            high=np.broadcast_to(obs.high, (e, n, *obs.shape)),
            dtype=obs.dtype,
        )
        if self.continuous:
            self.action_space = spaces.Box(low=-1, high=1, shape=(e, n, 1))
        else:
            self.action_space = spaces.MultiDiscrete(np.full((e, n), 3))

        shape = (e, n, *obs.shape)
        self.observations = self._core.obs_buffer.view(obs.dtype).reshape(shape)
        self.final_observations = self._core.final_obs_buffer.view(obs.dtype).reshape(shape)
        self.rewards = self._core.reward_buffer.reshape(e, n)
        self.terminations = self._core.terminated_buffer.view(np.bool_)
        self.truncations = self._core.truncated_buffer.view(np.bool_)
        self._episode = {
            "r": self._core.episode_return_buffer,
            "l": self._core.episode_length_buffer,
            "success": self._core.episode_success_buffer.view(np.bool_),
        }

    def reset(self, seed=None, options=None):
        """Starts a new episode everywhere; returns ``(observations, infos)``."""
        if seed is not None:
            self._core.reset(check_seed(seed))
        else:
            self._core.reset(None)
        self._seeded = True
        return self.observations, {}

    def step(self, actions):
        if not self._seeded:
            raise RuntimeError("call reset() before step()")
        e, n = self.num_envs, self.n_pistons
        a = np.asarray(actions)
        if self.continuous:
            ok = a.dtype.kind in "fiu" and a.shape in ((e, n), (e, n, 1))
            expected = f"numbers of shape ({e}, {n}) or ({e}, {n}, 1)"
        else:
            ok = a.dtype.kind in "iu" and a.shape == (e, n)
            expected = f"integers 0, 1 or 2 of shape ({e}, {n})"
        if not ok:
            raise InvalidAction(f"actions must be {expected}; got dtype {a.dtype}, shape {a.shape}")
        try:
            self._core.step(np.ascontiguousarray(a.reshape(e * n), dtype=np.float32))
        except ValueError as err:
            if str(err).startswith("the action"):  # the Rust side names the bad action
                raise InvalidAction(str(err)) from None
            raise
        done = self.terminations | self.truncations
        infos = {
            "final_observation": self.final_observations,
            "_final_observation": done,
            "episode": self._episode,
            "_episode": done,
        }
        return self.observations, self.rewards, self.terminations, self.truncations, infos

    def ball(self, env):
        """Environment ``env``'s ball: ``(x, y, vx, vy, angle, angular_velocity)``."""
        if isinstance(env, (bool, np.bool_)) or not isinstance(env, numbers.Integral):
            raise TypeError(f"env must be an integer, got {env!r}")
        if not 0 <= env < self.num_envs:
            raise IndexError(f"environment {env} is not in 0..{self.num_envs - 1}")
        return self._core.ball(int(env))

    def close(self):
        pass
