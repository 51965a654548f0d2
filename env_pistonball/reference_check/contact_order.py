"""In which order does the reference's Chipmunk solve the ball's contacts?

Runs heuristic ("slope") episodes of the real pistonball_v6 (the paper's settings,
n = 20, random rotation) and records, for every physics step in which the ball touches
two or more pistons, the order of the post-solve callbacks: Chipmunk calls them in the
order of its arbiter list, which is also the order its solver sweeps visit the
contacts. `env_pistonball/src/ball_space.rs` explains why that order matters.

Usage (the project venv: PY=$(scripts/python-venv.sh)):
    $PY env_pistonball/reference_check/contact_order.py [--episodes 30] [--seed0 100]
"""
import argparse
import os
import warnings
from collections import Counter

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
warnings.filterwarnings("ignore")

from pettingzoo.butterfly import pistonball_v6  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--episodes", type=int, default=30)
ap.add_argument("--seed0", type=int, default=100)
args = ap.parse_args()

env = pistonball_v6.env(n_pistons=20, time_penalty=-0.1, continuous=False, random_drop=False,
                        random_rotate=True, ball_mass=0.75, ball_friction=0.3,
                        ball_elasticity=1.5, max_cycles=125)
orders = Counter()
for ep in range(args.episodes):
    env.reset(seed=args.seed0 + ep)
    u = env.unwrapped
    step_order = []

    def post_solve(arb, space, data):
        a, b = arb.shapes
        other = b if a.body is u.ball else a
        if other.body in u.pistonList:
            step_order.append(u.pistonList.index(other.body))

    u.space.on_collision(None, None, post_solve=post_solve)
    while env.agents:
        agent = env.agent_selection
        if env.terminations[agent] or env.truncations[agent]:
            break
        i = u.agent_name_mapping[agent]
        step_order.clear()
        env.step(0 if 60 + 40 * i < u.ball.position.x else 2)
        if len(step_order) >= 2:
            orders[tuple(step_order)] += 1

right_to_left = sum(v for k, v in orders.items() if all(a > b for a, b in zip(k, k[1:])))
left_to_right = sum(v for k, v in orders.items() if all(a < b for a, b in zip(k, k[1:])))
total = sum(orders.values())
print(f"{args.episodes} episodes, {total} steps with the ball on two or more pistons: "
      f"solved right to left in {right_to_left}, left to right in {left_to_right}, "
      f"mixed in {total - right_to_left - left_to_right}")
for (i, j) in [(18, 17), (17, 18), (19, 18), (18, 19), (19, 17), (17, 19)]:
    print(f"  pistons {i} then {j}: {orders[(i, j)]}")
