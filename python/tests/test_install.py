"""`pip install ./python` goes through the package's build backend
(build_backend/cliplab_build_backend.py): maturin's, behind a check for cargo.

Both tests ask pip for a dry run, which stops after the package's metadata,
so nothing is compiled or installed.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1]


def pip_dry_run(path_dirs):
    """pip's dry-run install of ./python with PATH set to `path_dirs` only."""
    env = dict(os.environ, PATH=os.pathsep.join(str(d) for d in path_dirs))
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    return subprocess.run(
        [sys.executable, "-m", "pip", "install", "--dry-run", "--report", "-", "--quiet",
         "--no-build-isolation", "--no-deps", "--no-index", str(PACKAGE)],
        env=env, capture_output=True, text=True, timeout=300,
    )


def test_without_cargo_the_install_stops_at_once_and_says_what_to_install(tmp_path):
    # maturin's own backend would instead ask for puccinialin, which downloads a
    # Rust toolchain (absent here, so without the check this fails otherwise).
    empty = tmp_path / "bin"
    empty.mkdir()
    out = pip_dry_run([empty])
    assert out.returncode != 0, out.stdout
    assert "`cargo` is not on PATH" in out.stderr, out.stderr
    assert "https://rustup.rs" in out.stderr, out.stderr
    assert "puccinialin" not in out.stderr, out.stderr


def test_with_cargo_the_backend_hands_over_to_maturin():
    # The venv's bin first: maturin's backend runs the `maturin` executable,
    # which a build environment has on PATH. (Under `cargo test`, CARGO names
    # the cargo that runs it.)
    path = [Path(sys.executable).parent]
    if os.environ.get("CARGO"):
        path.append(Path(os.environ["CARGO"]).parent)
    path += os.environ.get("PATH", "").split(os.pathsep)
    out = pip_dry_run(path)
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    (item,) = report["install"]
    assert item["metadata"]["name"] == "cliplab-pistonball"
