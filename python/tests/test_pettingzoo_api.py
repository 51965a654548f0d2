"""PettingZoo's own conformance tests, unmodified, on the package."""

from functools import partial
from types import SimpleNamespace

import pytest
from pettingzoo.test import (
    api_test,
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
    seed_test,
)

import cliplab_pistonball as cp

# PettingZoo's tests report many problems as warnings ("Live agent was not
# given observation", ...): here every one is an error, except its advice on
# the vector mode's unbounded features (ball velocities have no hard bound).
pytestmark = [
    pytest.mark.filterwarnings("error::UserWarning"),
    pytest.mark.filterwarnings("ignore:Agent's m.* observation space value is .*infinity"),
]

CONFIGS = [
    pytest.param(dict(n_pistons=n, continuous=c), id=f"n{n}-{'continuous' if c else 'discrete'}")
    for n in (15, 20)
    for c in (False, True)
]
# Every observation mode once, at the defaults (n = 20, continuous).
MODES = [pytest.param(dict(obs_mode=m), id=m) for m in cp.OBS_MODES]


@pytest.mark.parametrize("kwargs", CONFIGS + MODES)
def test_parallel_api(kwargs):
    parallel_api_test(cp.parallel_env(**kwargs), num_cycles=1000)


@pytest.mark.parametrize("kwargs", CONFIGS + MODES)
def test_aec_api(kwargs):
    api_test(cp.env(**kwargs), num_cycles=1000)


@pytest.mark.parametrize("kwargs", CONFIGS + MODES)
def test_parallel_seed(kwargs):
    parallel_seed_test(partial(cp.parallel_env, **kwargs))


@pytest.mark.parametrize("kwargs", CONFIGS + MODES)
def test_aec_seed(kwargs):
    seed_test(partial(cp.env, **kwargs))


@pytest.mark.parametrize("kwargs", CONFIGS)
def test_max_cycles(kwargs):
    module = SimpleNamespace(
        parallel_env=partial(cp.parallel_env, **kwargs), env=partial(cp.env, **kwargs)
    )
    max_cycles_test(module)


def test_max_cycles_on_the_module():
    max_cycles_test(cp)


@pytest.mark.parametrize("kwargs", CONFIGS)
def test_render(kwargs):
    render_test(partial(cp.env, **kwargs))


def test_raw_env_is_the_aec_env():
    from pettingzoo import AECEnv

    raw = cp.raw_env(n_pistons=15)
    assert isinstance(raw, AECEnv)
    assert isinstance(raw.unwrapped, cp.PistonballParallelEnv)
    api_test(raw, num_cycles=200)
