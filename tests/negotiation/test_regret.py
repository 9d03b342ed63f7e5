"""Tests of the regret (Eq. 2): the formula, its caps, its variants, and its shapes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from nauts_drake.negotiation import ComputeRegret, RegretConfig


def _straight(n: int, t: int, speed: float = 1.0, dt: float = 0.2) -> tuple[np.ndarray, ...]:
    """N policies driving straight along +x at ``speed``; goal 5 m ahead."""
    actions = np.zeros((n, t, 2))
    actions[:, :, 0] = speed
    steps = np.arange(1, t + 1) * dt * speed
    displacements = np.zeros((n, t, 3))
    displacements[:, :, 0] = steps
    return actions, displacements, np.array([5.0, 0.0])


def _brute_force(actions: np.ndarray, displacements: np.ndarray, goal: np.ndarray,
                 cap: float) -> np.ndarray:
    """Eq. 2 written as loops, 1-based horizon steps."""
    n, t = actions.shape[:2]
    out = np.zeros((n, t))
    for i in range(n):
        for k in range(1, t + 1):
            s = displacements[i, k - 1, :2]
            dot = float(goal @ s)
            if dot <= 0 or np.linalg.norm(s) < 1e-3:
                angle = cap
            else:
                angle = min(np.linalg.norm(goal) * np.linalg.norm(s) / dot - 1.0, cap)
            effort = sum((k - j) * float(actions[i, j - 1] @ actions[i, j - 1])
                         for j in range(1, k + 1))
            out[i, k - 1] = angle + effort
    return out


def test_straight_to_goal_has_only_effort():
    actions, displacements, goal = _straight(2, 9)
    r = ComputeRegret(actions, displacements, goal)
    # |a|^2 = 1, so sum_{j<=k} (k - j) = k (k - 1) / 2; step 1 has zero effort.
    k = np.arange(1, 10)
    np.testing.assert_allclose(r, np.tile(k * (k - 1) / 2.0, (2, 1)), atol=1e-12)
    assert r[0, 0] == 0.0


def test_matches_brute_force_on_random_forecasts():
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (4, 9, 2))
    displacements = rng.normal(0, 1, (4, 9, 2))
    goal = np.array([3.0, -1.0])
    r = ComputeRegret(actions, displacements, goal)
    np.testing.assert_allclose(r, _brute_force(actions, displacements, goal, 10.0), atol=1e-10)


def test_angle_term_is_secant_minus_one_and_capped():
    goal = np.array([2.0, 0.0])
    angles = np.radians([0.0, 30.0, 60.0, 84.0, 85.0, 90.0, 135.0, 180.0])
    disp = np.stack([np.cos(angles), np.sin(angles)], axis=-1)[:, None, :]  # (8, 1, 2)
    r = ComputeRegret(np.zeros((8, 1, 2)), disp, goal, RegretConfig(angle_cap=10.0))[:, 0]
    expected = np.minimum(1.0 / np.cos(angles[:4]) - 1.0, 10.0)
    np.testing.assert_allclose(r[:4], expected, rtol=1e-12)
    np.testing.assert_array_equal(r[4:], 10.0)  # 85 deg already exceeds the cap (sec = 11.47)


def test_angle_term_is_continuous_up_to_the_cap():
    goal = np.array([1.0, 0.0])
    angles = np.linspace(0.0, np.pi, 2001)
    disp = np.stack([np.cos(angles), np.sin(angles)], axis=-1)[:, None, :]
    r = ComputeRegret(np.zeros((angles.size, 1, 2)), disp, goal)[:, 0]
    assert np.max(np.abs(np.diff(r))) < 0.2  # no jump at the cap or at 90 degrees
    assert np.all(np.diff(r) >= -1e-12)  # non-decreasing in the angle off the goal


def test_not_moving_is_capped_and_goal_reached_is_zero():
    cfg = RegretConfig(angle_cap=7.0)
    still = np.zeros((1, 3, 2))
    r = ComputeRegret(still, still, np.array([4.0, 1.0]), cfg)
    np.testing.assert_array_equal(r[0], [7.0, 7.0, 7.0])
    r_goal = ComputeRegret(still, still, np.array([0.0, 0.0]), cfg)
    np.testing.assert_array_equal(r_goal, 0.0)


def test_yaw_column_is_ignored():
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, (3, 5, 2))
    disp3 = rng.normal(size=(3, 5, 3))
    goal = np.array([1.0, 2.0])
    np.testing.assert_array_equal(
        ComputeRegret(actions, disp3, goal), ComputeRegret(actions, disp3[:, :, :2], goal)
    )


def test_paper_regret_rewards_slow_commands_and_progress_variant_counters_it():
    """Eq. 2 alone ranks a crawl (same heading, tiny effort) below full speed; the progress
    variant charges the crawl for the progress it did not make."""
    fast_a, fast_s, goal = _straight(1, 9, speed=1.0)
    slow_a, slow_s, _ = _straight(1, 9, speed=0.05)
    paper = RegretConfig()
    assert ComputeRegret(slow_a, slow_s, goal, paper).sum() < ComputeRegret(
        fast_a, fast_s, goal, paper).sum()
    prog = RegretConfig(variant="progress", progress_weight=100.0)
    assert ComputeRegret(slow_a, slow_s, goal, prog).sum() > ComputeRegret(
        fast_a, fast_s, goal, prog).sum()
    # The progress term itself: fraction of k/T of the way to the goal not covered.
    extra = ComputeRegret(slow_a, slow_s, goal, RegretConfig("progress")) - ComputeRegret(
        slow_a, slow_s, goal, paper)
    k = np.arange(1, 10)
    np.testing.assert_allclose(extra[0], np.maximum(0, k / 9 - k * 0.2 * 0.05 / 5.0), atol=1e-12)


def test_uncertainty_variant_adds_planar_variance_and_is_never_silent():
    actions, displacements, goal = _straight(2, 4)
    var = np.ones((2, 4, 3)) * np.array([0.1, 0.2, 5.0])
    base = ComputeRegret(actions, displacements, goal)
    unc = ComputeRegret(actions, displacements, goal,
                        RegretConfig(variant="uncertainty", uncertainty_weight=2.0), var)
    np.testing.assert_allclose(unc - base, 2.0 * 0.3, atol=1e-12)
    both = ComputeRegret(actions, displacements, goal, RegretConfig("progress_uncertainty"),
                         var[:, :, 0] + var[:, :, 1])
    assert both.shape == (2, 4)
    with pytest.raises(ValueError, match="needs the variance"):
        ComputeRegret(actions, displacements, goal, RegretConfig(variant="uncertainty"))
    with pytest.raises(ValueError, match="does not use variance"):
        ComputeRegret(actions, displacements, goal, RegretConfig(), var)
    with pytest.raises(ValueError, match="unknown regret variant"):
        ComputeRegret(actions, displacements, goal, RegretConfig(variant="mine"))


@pytest.mark.parametrize(
    ("a_shape", "s_shape", "g_shape"),
    [((2, 3), (2, 3, 2), (2,)), ((2, 3, 3), (2, 3, 2), (2,)), ((2, 3, 2), (2, 4, 2), (2,)),
     ((2, 3, 2), (2, 3, 4), (2,)), ((2, 3, 2), (2, 3, 2), (3,))],
)
def test_wrong_shapes_raise(a_shape, s_shape, g_shape):
    with pytest.raises(ValueError):
        ComputeRegret(np.zeros(a_shape), np.zeros(s_shape), np.zeros(g_shape))


def test_non_finite_inputs_give_nan_where_they_reach():
    actions, displacements, goal = _straight(3, 5)
    actions[0, 2, 1] = np.nan  # effort from step 3 on
    displacements[1, 3, 0] = np.inf  # angle at step 4 only
    r = ComputeRegret(actions, displacements, goal)
    assert np.isfinite(r[0, :2]).all() and np.isnan(r[0, 2:]).all()
    assert np.isnan(r[1, 3]) and np.isfinite(np.delete(r[1], 3)).all()
    assert np.isfinite(r[2]).all()
    assert np.isnan(ComputeRegret(actions, displacements, np.array([np.nan, 1.0]))).all()


def test_config_is_yaml_loadable_plain_dataclass():
    from pydrake.common.yaml import yaml_load_typed

    config = yaml_load_typed(schema=RegretConfig,
                             data="variant: progress\nangle_cap: 5.0\nprogress_weight: 2.5\n")
    assert config.variant == "progress"
    assert (config.angle_cap, config.progress_weight) == (5.0, 2.5)
    assert config.min_displacement == RegretConfig().min_displacement  # defaults kept


_finite = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(1, 6), t=st.integers(1, 12), data=st.data(),
    variant=st.sampled_from(["paper", "progress"]),
)
def test_property_shape_nonnegative_finite(n, t, data, variant):
    actions = data.draw(arrays(np.float64, (n, t, 2), elements=_finite))
    disp = data.draw(arrays(np.float64, (n, t, 2), elements=_finite))
    goal = data.draw(arrays(np.float64, (2,), elements=_finite))
    cfg = RegretConfig(variant=variant)
    r = ComputeRegret(actions, disp, goal, cfg)
    assert r.shape == (n, t) and r.dtype == np.float64
    assert np.isfinite(r).all() and (r >= 0).all()
    if math.hypot(*goal) >= cfg.min_goal_distance and variant == "paper":
        np.testing.assert_allclose(r, _brute_force(actions, disp, goal, cfg.angle_cap),
                                   atol=1e-9)
    # Effort alone (zero displacement caps every angle term) is non-decreasing along k.
    still = ComputeRegret(actions, np.zeros_like(disp), goal)
    assert (np.diff(still, axis=1) >= -1e-9).all()
