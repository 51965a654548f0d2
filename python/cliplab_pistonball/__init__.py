"""PettingZoo's pistonball_v6 on cliplab's Rust port (Chipmunk's step, in Rust).

    from cliplab_pistonball import parallel_env
    env = parallel_env(n_pistons=20, continuous=False)
    observations, infos = env.reset(seed=0)

Same API, arguments and defaults as ``pettingzoo.butterfly.pistonball_v6``
(``parallel_env``, ``env``, ``raw_env``), plus ``obs_mode`` (one of
``OBS_MODES``) and ``VectorPistonball``, a batched entry that steps many
environments into numpy arrays in place.
"""

from ._config import OBS_MODES, InvalidAction
from ._parallel import Ball, Piston, PistonballParallelEnv, Vec2d, env, parallel_env, raw_env
from ._vector import VectorPistonball

__all__ = [
    "OBS_MODES",
    "Ball",
    "InvalidAction",
    "Piston",
    "PistonballParallelEnv",
    "Vec2d",
    "VectorPistonball",
    "env",
    "parallel_env",
    "raw_env",
]
__version__ = "0.1.0"
