"""The same policy gives the same episode statistics through Python as through
`env-pistonball rollout` (the 1000-episode figures: rollout_compare.py)."""

import math

import pytest
from rollout_compare import compare, std_from_ci, std_of_mean


@pytest.mark.parametrize("preset", ["paper", "reference"])
def test_heuristic_plays_exactly_rollouts_episodes(env_pistonball_bin, preset):
    ours, ref = compare(env_pistonball_bin, "heuristic", episodes=200, seed=11, preset=preset)
    assert ours["success_rate"] == ref["success_rate"]
    for field in ("length_mean", "return_mean", "return_std"):
        assert math.isclose(ours[field], ref[field], rel_tol=1e-12, abs_tol=1e-12), field
    # The heuristic succeeds often (the game is not trivially lost or won).
    assert 0.5 < ref["success_rate"] < 1.0


@pytest.mark.parametrize("preset", ["paper", "reference"])
def test_random_policy_agrees_within_the_confidence_interval(env_pistonball_bin, preset):
    ours, ref = compare(env_pistonball_bin, "random", episodes=100, seed=3, preset=preset)
    for field in ("length_mean", "return_mean"):
        se = math.hypot(std_of_mean(ours, field), std_from_ci(ref, field))
        # 3.29 standard errors: a 0.1% chance of failing for two samples of one law.
        assert abs(ours[field] - ref[field]) <= 3.29 * se + 1e-9, (field, ours[field], ref[field], se)
    assert abs(ours["success_rate"] - ref["success_rate"]) <= 0.1
