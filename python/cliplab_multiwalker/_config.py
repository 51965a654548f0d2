"""multiwalker_v9's constructor arguments, type-checked for the Rust side."""

from __future__ import annotations

import numbers
import secrets

import numpy as np

# multiwalker_v9's constructor arguments and defaults (MultiWalkerEnv.__init__
# in pettingzoo/sisl/multiwalker/multiwalker_base.py), less render_mode, in
# its order; then this package's own max_cycles_truncates.
DEFAULTS = dict(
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
    max_cycles_truncates=False,
)

_INTS = ("n_walkers", "terrain_length", "max_cycles")
_FLOATS = ("position_noise", "angle_noise", "forward_reward", "terminate_reward", "fall_reward")
_BOOLS = ("shared_reward", "terminate_on_fall", "remove_on_fall", "max_cycles_truncates")

SEED_MAX = 2**64 - 1


class InvalidArgument(ValueError, TypeError):
    """A constructor argument of the wrong type or out of range.

    A ValueError whose message names the argument and what it takes; also a
    TypeError, which is what a wrong type usually raises in Python.
    """


class InvalidAction(ValueError, AssertionError):
    """An action the environment cannot take.

    A ValueError with a message naming the walker and the problem; also an
    AssertionError, which is what multiwalker_v9 raises (through PettingZoo's
    ClipOutOfBoundsWrapper) for a NaN or a wrong shape.
    """


def core_args(**kwargs):
    """The Rust constructor's configuration dict (the names in DEFAULTS), type-checked.

    Ranges are checked on the Rust side (env_multiwalker's Config::validate),
    which raises ValueError naming the argument and its allowed range.
    """
    out = {}
    for name in DEFAULTS:
        value = kwargs[name]
        if name in _INTS:
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
                raise InvalidArgument(f"{name} must be an integer, got {value!r}")
            value = int(value)
            # The Rust side takes 64-bit integers and checks the real range.
            if not -(2**63) <= value < 2**63:
                raise InvalidArgument(
                    f"invalid value {value} for `{name}`: out of range (not even a 64-bit integer)"
                )
        elif name in _FLOATS:
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
                raise InvalidArgument(f"{name} must be a number, got {value!r}")
            value = float(value)
        else:
            if not isinstance(value, (bool, np.bool_)):
                raise InvalidArgument(f"{name} must be True or False, got {value!r}")
            value = bool(value)
        out[name] = value
    return out


def check_seed(seed):
    """A seed as the Rust side takes it (an integer in [0, 2**64)), or a fresh one for None."""
    if seed is None:
        return secrets.randbits(64)
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, numbers.Integral):
        raise InvalidArgument(f"seed must be an integer or None, got {seed!r}")
    seed = int(seed)
    if not 0 <= seed <= SEED_MAX:
        raise InvalidArgument(f"seed must be in [0, 2**64), got {seed}")
    return seed


def actions_to_f32(actions, agents, n_walkers, index):
    """The step's actions (one per agent in `agents`) as n_walkers * 4 float32.

    A walker not in `agents` (done) gets zeros, which the game ignores.
    Raises InvalidAction naming the first bad action; NaN is refused on the
    Rust side. Out-of-range values are clipped there.
    """
    out = np.zeros((n_walkers, 4), dtype=np.float32)
    for agent in agents:
        value = actions[agent]
        try:
            arr = np.asarray(value)
        except ValueError:  # ragged
            raise InvalidAction(f"the action for {agent} is {value!r}; actions are 4 numbers (shape (4,))") from None
        if arr.dtype.kind not in "fiu":
            raise InvalidAction(
                f"the action for {agent} is {value!r}; actions are 4 numbers (shape (4,), clipped to [-1, 1])"
            )
        if arr.shape != (4,):
            raise InvalidAction(f"the action for {agent} has shape {arr.shape}; actions have shape (4,)")
        out[index[agent]] = arr
    return out.reshape(-1)
