"""Where the port's binary is: $CARGO_TARGET_DIR/release/env-multiwalker, or
target/release/ of this checkout when the variable is unset. Shared by the
scripts that run the port beside the reference."""
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent.parent


def default_bin():
    target = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
    return str(Path(target) / "release" / "env-multiwalker")
