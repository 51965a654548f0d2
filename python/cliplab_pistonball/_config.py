"""Constructor arguments shared by the parallel and the batched environment."""

from __future__ import annotations

import functools
import inspect
import numbers
import secrets

import numpy as np
from gymnasium import spaces

# The observation modes of env_pistonball. The Rust side parses obs_mode (as
# `env-pistonball --set obs_mode=...` does) and reports each mode's dtype and
# shape, so a mode added there needs only its name added here (for the docs
# and the tests that run every mode).
OBS_MODES = ("pixels", "pixels64", "vector", "local")

# pistonball_v6's constructor arguments and defaults, plus obs_mode.
DEFAULTS = dict(
    n_pistons=20,
    time_penalty=-0.1,
    continuous=True,
    random_drop=True,
    random_rotate=True,
    ball_mass=0.75,
    ball_friction=0.3,
    ball_elasticity=1.5,
    max_cycles=125,
    obs_mode="pixels",
)

_INTS = ("n_pistons", "max_cycles")
_FLOATS = ("time_penalty", "ball_mass", "ball_friction", "ball_elasticity")
_BOOLS = ("continuous", "random_drop", "random_rotate")

SEED_MAX = 2**64 - 1


def takes_environment_arguments(*, keyword_only=False):
    """Gives a constructor the environment arguments (the names in DEFAULTS,
    with their defaults), so the two environments list them once, here.

    The constructor is written ``def __init__(self, <its own parameters>,
    **env)`` and is called with ``env`` holding every name of DEFAULTS. Its
    signature, as ``inspect.signature`` and ``help()`` show it and as calls
    are checked against, is pistonball_v6's plus ``obs_mode`` last: with
    ``keyword_only``, the constructor's own parameters then the environment
    arguments after a ``*``; without, ``self``, the environment arguments, the
    constructor's own (``render_mode``), then ``obs_mode``.
    """

    def decorate(init):
        params = inspect.signature(init).parameters.values()
        own = [p for p in params if p.kind is not inspect.Parameter.VAR_KEYWORD]
        kind = inspect.Parameter.KEYWORD_ONLY if keyword_only else inspect.Parameter.POSITIONAL_OR_KEYWORD
        env = {name: inspect.Parameter(name, kind, default=value) for name, value in DEFAULTS.items()}
        obs_mode = env.pop("obs_mode")
        if keyword_only:  # (self, num_envs=8, *, n_pistons=20, ..., obs_mode="pixels")
            order = [*own, *env.values(), obs_mode]
        else:  # (self, n_pistons=20, ..., max_cycles=125, render_mode=None, obs_mode="pixels")
            order = [own[0], *env.values(), *own[1:], obs_mode]
        signature = inspect.Signature(order)

        @functools.wraps(init)
        def constructor(*args, **kwargs):
            bound = signature.bind(*args, **kwargs)
            bound.apply_defaults()
            return init(**bound.arguments)

        constructor.__signature__ = signature
        return constructor

    return decorate


def core_args(**kwargs):
    """The Rust constructors' configuration dict (the names in DEFAULTS), type-checked.

    Values are range-checked on the Rust side (env_pistonball's Config), which
    raises ValueError naming the argument and its allowed range.
    """
    out = {}
    for name in DEFAULTS:
        value = kwargs[name]
        if name in _INTS:
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
                raise TypeError(f"{name} must be an integer, got {value!r}")
            value = int(value)
            # The Rust side takes 64-bit integers and checks the real range.
            if not -(2**63) <= value < 2**63:
                raise ValueError(f"invalid value {value} for `{name}`: out of range (not even a 64-bit integer)")
        elif name in _FLOATS:
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
                raise TypeError(f"{name} must be a number, got {value!r}")
            value = float(value)
        elif name in _BOOLS:
            if not isinstance(value, (bool, np.bool_)):
                raise TypeError(f"{name} must be True or False, got {value!r}")
            value = bool(value)
        elif name == "obs_mode":
            if not isinstance(value, str):
                raise TypeError(f"obs_mode must be a string (one of {', '.join(OBS_MODES)}), got {value!r}")
        out[name] = value
    return out


def check_seed(seed):
    """A seed as the Rust side takes it (an integer in [0, 2**64)), or a fresh one for None."""
    if seed is None:
        return secrets.randbits(64)
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, numbers.Integral):
        raise TypeError(f"seed must be an integer or None, got {seed!r}")
    seed = int(seed)
    if not 0 <= seed <= SEED_MAX:
        raise ValueError(f"seed must be in [0, 2**64), got {seed}")
    return seed


def observation_space(core):
    """One agent's observation space, from the Rust side's layout."""
    dtype = np.dtype(core.obs_dtype)
    shape = tuple(core.obs_shape)
    if dtype == np.uint8:
        return spaces.Box(low=0, high=255, shape=shape, dtype=np.uint8)
    return spaces.Box(low=-np.inf, high=np.inf, shape=shape, dtype=dtype)


def action_space(continuous):
    """pistonball_v6's action space."""
    if continuous:
        return spaces.Box(low=-1, high=1, shape=(1,))
    return spaces.Discrete(3)


class InvalidAction(ValueError, AssertionError):
    """An action the environment cannot take.

    A ValueError with a message naming the agent and the problem; also an
    AssertionError, which is what pistonball_v6 raises (through PettingZoo's
    AssertOutOfBoundsWrapper), so code written for the reference still catches it.
    """


def actions_to_f32(values, continuous, n):
    """Actions (a sequence of n per-agent actions, or an array) as float32 of n values.

    Raises InvalidAction with the index of the first bad one. The values
    themselves (0/1/2, not NaN) are checked on the Rust side.
    """
    try:
        arr = np.asarray(values)
    except ValueError:  # ragged: some actions have other shapes
        raise InvalidAction(_first_bad(values, continuous)) from None
    if continuous:
        if arr.dtype.kind not in "fiu" or arr.size != n or arr.shape not in ((n,), (n, 1)):
            raise InvalidAction(_first_bad(values, continuous))
    elif arr.dtype.kind not in "iub" or arr.shape != (n,):
        raise InvalidAction(_first_bad(values, continuous))
    if not continuous and ((arr < 0).any() or (arr > 2).any()):
        raise InvalidAction(_first_bad(values, continuous))
    return np.ascontiguousarray(arr.reshape(n), dtype=np.float32)


def _first_bad(values, continuous):
    for i, v in enumerate(values):
        problem = _problem(v, continuous)
        if problem:
            return f"the action for piston_{i} {problem}"
    return "actions of mixed types; give one action per agent"


def _problem(v, continuous):
    if continuous:
        a = np.asarray(v)
        if a.dtype.kind not in "fiu":
            return f"is {v!r}; continuous actions are numbers (shape (1,), clipped to [-1, 1])"
        if a.size != 1:
            return f"has shape {a.shape}; continuous actions have shape (1,)"
        return None
    if isinstance(v, (bool, np.bool_)):
        return None
    if isinstance(v, numbers.Integral) or (isinstance(v, np.ndarray) and v.shape == () and v.dtype.kind in "iu"):
        if 0 <= int(v) <= 2:
            return None
        return f"is {int(v)}; discrete actions are 0 (down), 1 (hold) or 2 (up)"
    return f"is {v!r}; discrete actions are the integers 0 (down), 1 (hold) or 2 (up)"
