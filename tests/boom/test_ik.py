"""IK: round trips FK(IK(p)) = p, unreachable targets, reference DLS step = compiled step."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jumboctl.boom._ik import (
    UnreachableError,
    analytic_seed,
    dls_step,
    dls_step_nb,
    hold_direction,
    hold_path,
    ik,
)
from jumboctl.boom._kinematics import fk, jacobian
from jumboctl.errors import ParameterError

from .conftest import BOOM, q_in_range

P = BOOM.params


@settings(max_examples=200, deadline=None)
@given(q_in_range())
def test_round_trip_on_random_reachable_targets(q: np.ndarray) -> None:
    target = fk(BOOM, q)
    res = ik(BOOM, target.collar, target.direction)
    got = fk(BOOM, res.q)  # reference FK, independent of the compiled IK
    assert np.linalg.norm(got.collar - target.collar) <= 1e-3
    angle = math.degrees(math.acos(min(1.0, float(got.direction @ target.direction))))
    assert angle <= 0.1
    assert BOOM.in_range(res.q)


@settings(max_examples=50, deadline=None)
@given(q_in_range(), st.floats(0.0, 1.8))
def test_warm_start_and_feed_extension_preference(q: np.ndarray, q7: float) -> None:
    target = fk(BOOM, q)
    res = ik(BOOM, target.collar, target.direction, q0=q, feed_extension=q7)
    got = fk(BOOM, res.q)
    assert np.linalg.norm(got.collar - target.collar) <= 1e-3
    # warm-started from an exact solution: no iterations needed
    assert res.iterations == 0


def test_analytic_seed_is_exact_for_a_parallel_hole() -> None:
    p = np.array([9.0, 1.0, 1.2])
    q = analytic_seed(BOOM, p, [1, 0, 0])
    got = fk(BOOM, q)
    assert np.linalg.norm(got.collar - p) < 1e-6
    np.testing.assert_allclose(got.direction, [1, 0, 0], atol=1e-9)
    assert q[3] == 0.0 and q[6] == pytest.approx(BOOM.pref[6])


def test_far_target_is_unreachable_with_reason() -> None:
    with pytest.raises(UnreachableError) as info:
        ik(BOOM, [14.0, 0.0, 0.0], [1, 0, 0])
    e = info.value
    assert isinstance(e, ValueError)
    assert e.position_error > 0.1
    assert any("boom_extension (max" in n for n in e.joints_at_limits)
    assert "wrist needed at" in str(e)
    assert "mm" in str(e) and "deg" in str(e)


def test_direction_beyond_the_wrist_is_unreachable() -> None:
    # feed pointing straight back at the rig cannot be reached by any wrist setting
    with pytest.raises(UnreachableError) as info:
        ik(BOOM, [6.0, 0.0, 0.0], [-1, 0, 0])
    assert info.value.angle_error > math.radians(1.0) or info.value.position_error > 1e-3
    assert info.value.joints_at_limits


def test_bad_inputs_are_parameter_errors() -> None:
    with pytest.raises(ParameterError, match="direction"):
        ik(BOOM, [7, 0, 0], [0, 0, 0])
    with pytest.raises(ParameterError, match="collar"):
        ik(BOOM, [7, 0], [1, 0, 0])
    with pytest.raises(ParameterError, match="feed_extension"):
        ik(BOOM, [7, 0, 0], [1, 0, 0], feed_extension=3.0)


@settings(max_examples=100, deadline=None)
@given(q_in_range(margin=0.02), q_in_range())
def test_compiled_dls_step_equals_reference(q: np.ndarray, q_target: np.ndarray) -> None:
    t = fk(BOOM, q_target)
    ref = dls_step(BOOM, q, t.collar, t.direction, P.pref, 0.05, 0.05)
    out = np.empty(7)
    dls_step_nb(q, t.collar, t.direction, P.geo, P.lo, P.hi, P.pref, 0.05, 0.05, out)
    np.testing.assert_allclose(out, ref, atol=1e-9)


def test_null_space_step_keeps_the_hole_and_moves_toward_preferred() -> None:
    q = np.array([0.2, 0.3, 1.0, 0.6, -0.3, -0.2, 0.3])  # far from q_pref in roll and feed
    t = fk(BOOM, q)
    q1 = dls_step(BOOM, q, t.collar, t.direction, P.pref, 1e-4, 0.05)
    moved = fk(BOOM, q1)
    dq = q1 - q
    assert np.linalg.norm(dq) > 1e-3
    # first-order task motion is ~0: the step lies in the null space of the 5-DOF task
    J = jacobian(BOOM, q)
    assert np.linalg.norm(J[:3] @ dq) < 1e-5 * np.linalg.norm(dq) * 10
    assert np.linalg.norm(moved.collar - t.collar) < 0.02 * np.linalg.norm(dq)
    w = 1.0 / (P.hi - P.lo)
    assert np.linalg.norm(w * (q1 - P.pref)) < np.linalg.norm(w * (q - P.pref))


@settings(max_examples=100, deadline=None)
@given(st.floats(-0.6, 0.6), st.floats(-0.3, 0.9), st.floats(0.0, 2.2))
def test_parallel_holding_keeps_the_feed_parallel(q1: float, q2: float, q3: float) -> None:
    q = np.array([q1, q2, q3, 0.0, 0.0, 0.0, 0.5])
    held = hold_direction(BOOM, q)
    # jumbo_domain.md §4.3: for q4 = 0, q5 = −q2, q6 = −q1
    assert held[4] == pytest.approx(-q2, abs=1e-12)
    assert held[5] == pytest.approx(-q1, abs=1e-12)
    np.testing.assert_allclose(fk(BOOM, held).direction, [1, 0, 0], atol=1e-12)


def test_parallel_holding_to_a_given_direction_with_roll() -> None:
    u = np.array([0.99, 0.05, 0.13])
    u /= np.linalg.norm(u)
    for q1 in np.linspace(-0.5, 0.5, 5):
        q = np.array([q1, 0.4, 1.0, 0.3, 0.0, 0.0, 0.5])
        np.testing.assert_allclose(fk(BOOM, hold_direction(BOOM, q, u)).direction, u, atol=1e-12)


def test_parallel_holding_beyond_the_wrist_range_raises() -> None:
    q = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.5])
    with pytest.raises(UnreachableError, match="feed_swing"):
        hold_direction(BOOM, q, [0.3, 1.0, 0.0])


def test_parallel_holding_along_a_boom_move() -> None:
    a = np.array([-0.5, -0.1, 0.2, 0.0, 0.0, 0.0, 0.3])
    b = np.array([0.6, 0.8, 2.0, 0.4, 0.0, 0.0, 1.5])
    u = np.array([0.995, 0.0, 0.0998])
    path = hold_path(BOOM, a, b, n=40, direction=u)
    assert path.shape == (40, 7)
    for q in path:
        np.testing.assert_allclose(fk(BOOM, q).direction, u / np.linalg.norm(u), atol=1e-12)
    # the boom joints move as commanded, only the wrist compensates
    np.testing.assert_allclose(
        path[[0, -1]][:, [0, 1, 2, 3, 6]], np.array([a, b])[:, [0, 1, 2, 3, 6]]
    )


def test_feed_roll_resolves_the_redundancy_to_that_roll() -> None:
    """ik(feed_roll=r) reaches the same hole with the feed rotation at r (the two rolls put
    the wrist on opposite sides of the feed axis); a roll outside the joint is refused."""
    p, u = np.array([9.0, 1.0, 2.5]), np.array([1.0, 0.0, 0.05])
    wrists = []
    for r in (0.0, math.pi * 0.9):
        res = ik(BOOM, p, u, feed_roll=r)
        got = fk(BOOM, res.q)
        assert np.linalg.norm(got.collar - p) <= 1e-3
        assert abs(res.q[3] - r) < math.radians(10.0)
        from jumboctl.boom._kinematics import frames

        wrists.append(frames(BOOM, res.q)[3, :3, 3])
    assert wrists[0][2] > p[2] + 0.1 and wrists[1][2] < p[2] - 0.1  # head above, then below
    with pytest.raises(ParameterError, match="feed_roll"):
        ik(BOOM, p, u, feed_roll=4.0)
