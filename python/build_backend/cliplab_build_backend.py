"""pip's build backend for cliplab-pistonball: maturin's, after a check for cargo.

Without `cargo` on PATH (and MATURIN_NO_INSTALL_RUST unset), maturin's own
backend does not fail: it adds `puccinialin` to the build requirements, which
downloads rustup and a whole Rust toolchain into the user's cache folder and
builds with that, with no question asked. This package is built from source
on every install, so that is what `pip install ./python` would do on a
machine without Rust. Instead, every hook here first checks for cargo and
stops with what to install; with cargo found, maturin runs as usual.
"""

from __future__ import annotations

import functools
import shutil

import maturin

RUST_NEEDED = (
    "cliplab-pistonball compiles its Rust extension on install, and `cargo` is not on PATH.\n"
    "Install Rust 1.95 or newer (https://rustup.rs, then open a new shell or run\n"
    "`. \"$HOME/.cargo/env\"`) and run `pip install ./python` again.\n"
    "(This package stops here rather than let maturin download a Rust toolchain by itself.)"
)


# The PEP 517 hooks that maturin defines; each is maturin's, behind the check.
HOOKS = (
    "get_requires_for_build_wheel",
    "get_requires_for_build_editable",
    "get_requires_for_build_sdist",
    "prepare_metadata_for_build_wheel",
    "prepare_metadata_for_build_editable",
    "build_wheel",
    "build_editable",
    "build_sdist",
)


def _after_cargo_check(hook):
    @functools.wraps(hook)
    def checked(*args, **kwargs):
        if shutil.which("cargo") is None:
            # Printed by pip as the build's error, with no traceback.
            raise SystemExit(RUST_NEEDED)
        return hook(*args, **kwargs)

    return checked


for _name in HOOKS:
    if hasattr(maturin, _name):
        globals()[_name] = _after_cargo_check(getattr(maturin, _name))
