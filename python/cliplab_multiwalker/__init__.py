"""PettingZoo SISL's multiwalker_v9 on cliplab's rapier2d port (env_multiwalker).

    from cliplab_multiwalker import parallel_env
    env = parallel_env(n_walkers=3)
    observations, infos = env.reset(seed=0)

Same API, arguments and defaults as ``pettingzoo.sisl.multiwalker_v9``
(``parallel_env``, ``env``, ``raw_env``), plus ``max_cycles_truncates``
(keyword only): the cap ends an episode as a truncation instead of v9's
termination. ``render_mode``: None, ``"rgb_array"`` (``render()`` returns the
400 x 600 x 3 uint8 frame) or ``"human"`` (a pygame window: the ``human``
extra).
"""

from ._config import InvalidAction, InvalidArgument
from ._parallel import MultiwalkerParallelEnv, env, parallel_env, raw_env

__all__ = [
    "InvalidAction",
    "InvalidArgument",
    "MultiwalkerParallelEnv",
    "env",
    "parallel_env",
    "raw_env",
]
__version__ = "0.1.0"
