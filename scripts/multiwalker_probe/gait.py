"""The scripted gait of env_multiwalker/src/gait.rs, the same logic: a fixed
rhythm of joint targets that each walker tracks with a clipped proportional
controller on its own joint angles (obs 4, 6 - 1, 9, 11 - 1)."""
import math
import numpy as np

PERIOD = 32  # steps per gait cycle
GAIN = 3.0   # action per radian of error


def targets(t):
    """[hip(-1), knee(-1), hip(+1), knee(+1)] at step t of the episode."""
    phase = 2.0 * math.pi * (t % PERIOD) / PERIOD
    s, c = math.sin(phase), math.cos(phase)
    return [0.1 + 0.5 * s, -0.7 + 0.4 * c, 0.1 - 0.5 * s, -0.7 - 0.4 * c]


def action(obs, t):
    q = [float(obs[4]), float(obs[6]) - 1.0, float(obs[9]), float(obs[11]) - 1.0]
    tg = targets(t)
    return np.array([min(1.0, max(-1.0, GAIN * (tg[k] - q[k]))) for k in range(4)], np.float32)
