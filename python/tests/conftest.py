"""Shared setup of the cliplab_pistonball and cliplab_multiwalker tests.

Run by `cargo test --release -p cliplab-tests --test python_package` (which
builds and installs the package into the project venv first), or by hand:

    PY=$(scripts/python-venv.sh)
    $PY -m pip uninstall --yes cliplab_pistonball; $PY -m pip install ./python
    $PY -m pytest python/tests
"""

import os
from pathlib import Path

import pytest

# pygame (render_mode="human", the reference env) without a display.
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

REPO = Path(__file__).resolve().parents[2]


def _binary(name, variable, crate):
    path = Path(os.environ.get(variable, REPO / "target/release" / name))
    if not path.is_file():
        pytest.fail(
            f"{path} is missing: build it first (cargo build --release -p {crate}), "
            f"or point {variable} at it"
        )
    return path


@pytest.fixture(scope="session")
def env_multiwalker_bin():
    """The env-multiwalker binary that the statistics are compared with."""
    return _binary("env-multiwalker", "CLIPLAB_ENV_MULTIWALKER", "env_multiwalker")


@pytest.fixture(scope="session")
def env_pistonball_bin():
    """The env-pistonball binary that the statistics are compared with."""
    path = Path(os.environ.get("CLIPLAB_ENV_PISTONBALL", REPO / "target/release/env-pistonball"))
    if not path.is_file():
        pytest.fail(
            f"{path} is missing: build it first (cargo build --release -p env_pistonball), "
            "or point CLIPLAB_ENV_PISTONBALL at it"
        )
    return path
