"""Joint <-> actuator mapping: law of cosines both ways, rear-arm differential, forces."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jumboctl.boom._cylinders import (
    actuator_forces,
    actuator_jacobian,
    actuator_ranges,
    actuators_to_joints,
    actuators_to_joints_into,
    actuators_to_joints_nb,
    cosine_angle,
    cosine_arm,
    cosine_length,
    cylinder_params,
    joints_to_actuators,
    rear_angles,
    rear_lengths,
    rear_lengths_reference,
)
from jumboctl.errors import ParameterError

from .conftest import BOOM, q_in_range

CYL = cylinder_params(BOOM)


@settings(max_examples=150, deadline=None)
@given(st.floats(0.2, 2.0), st.floats(0.2, 2.0), st.floats(0.1, 3.0), st.floats(0.0, 1.0))
def test_law_of_cosines_round_trip_and_moment_arm(
    a: float, b: float, phi0: float, f: float
) -> None:
    # choose theta so that the included angle phi0 + theta lies in (0.05, pi - 0.05)
    theta = 0.05 + f * (math.pi - 0.1) - phi0
    L = cosine_length(theta, a, b, phi0)
    assert abs(a - b) <= L <= a + b
    assert cosine_angle(L, a, b, phi0) == pytest.approx(theta, abs=1e-9)
    h = 1e-6
    fd = (cosine_length(theta + h, a, b, phi0) - cosine_length(theta - h, a, b, phi0)) / (2 * h)
    assert cosine_arm(theta, a, b, phi0) == pytest.approx(fd, rel=1e-6, abs=1e-9)
    # the arm never exceeds the shorter pivot distance (a·b·sinφ/L = distance of axis to line)
    assert cosine_arm(theta, a, b, phi0) <= min(a, b) + 1e-12


def test_domain_illustrative_lift_geometry() -> None:
    # jumbo_domain.md §4.5: a = 0.85, b = 1.9, phi0 = 60 deg over -20..+55 deg -> L 1.36..2.39 m
    a, b, phi0 = 0.85, 1.9, math.radians(60)
    assert cosine_length(math.radians(-20), a, b, phi0) == pytest.approx(1.36, abs=0.01)
    assert cosine_length(math.radians(55), a, b, phi0) == pytest.approx(2.39, abs=0.01)


@settings(max_examples=50, deadline=None)
@given(q_in_range())
def test_the_allocation_free_inverse_is_the_array_one(q: np.ndarray) -> None:
    """actuators_to_joints_into (the plant's, writing into its seed) gives the same bits as
    actuators_to_joints_nb."""
    s = joints_to_actuators(BOOM, q)
    guess = np.array([0.05, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0])
    want = actuators_to_joints_nb(s, CYL, guess)
    got = guess.copy()
    actuators_to_joints_into(s[0], s[1], s[2], s[3], s[4], s[5], s[6], CYL, got)
    np.testing.assert_array_equal(got, want)


@settings(max_examples=100, deadline=None)
@given(q_in_range())
def test_rear_arm_compiled_equals_reference_and_jacobian_matches_fd(q: np.ndarray) -> None:
    Ll, Lr, jac = rear_lengths(q[0], q[1], CYL)
    np.testing.assert_allclose([Ll, Lr], rear_lengths_reference(BOOM, q[0], q[1]), atol=1e-12)
    h = 1e-6
    for j, dq in enumerate(([h, 0.0], [0.0, h])):
        p = rear_lengths_reference(BOOM, q[0] + dq[0], q[1] + dq[1])
        m = rear_lengths_reference(BOOM, q[0] - dq[0], q[1] - dq[1])
        np.testing.assert_allclose(jac[:, j], (p - m) / (2 * h), atol=1e-7)


def test_rear_arm_is_differential() -> None:
    # both cylinders extend -> lift; left extends / right retracts -> swing (to the right)
    _, _, jac = rear_lengths(0.0, math.radians(10.0), CYL)
    assert jac[0, 1] > 0 and jac[1, 1] > 0
    assert jac[0, 1] == pytest.approx(jac[1, 1])
    assert jac[0, 0] == pytest.approx(-jac[1, 0])
    assert jac[0, 0] < 0 < jac[1, 0]
    # the pair controls both DOF over the whole range: the 2x2 map never degenerates
    dets = []
    for q1 in np.linspace(BOOM.lo[0], BOOM.hi[0], 25):
        for q2 in np.linspace(BOOM.lo[1], BOOM.hi[1], 25):
            dets.append(abs(np.linalg.det(rear_lengths(q1, q2, CYL)[2])))
    assert min(dets) > 0.1


@settings(max_examples=150, deadline=None)
@given(q_in_range())
def test_whole_boom_round_trip(q: np.ndarray) -> None:
    s = joints_to_actuators(BOOM, q)
    back = actuators_to_joints(BOOM, s)
    np.testing.assert_allclose(back, q, atol=1e-9)
    q1, q2, res = rear_angles(s[0], s[1], CYL, 0.0, 0.3)
    assert res < 1e-10
    assert (q1, q2) == pytest.approx((q[0], q[1]), abs=1e-9)


@settings(max_examples=100, deadline=None)
@given(q_in_range(margin=0.01), st.lists(st.floats(-1e5, 1e5), min_size=7, max_size=7))
def test_actuator_forces_do_the_same_virtual_work(q: np.ndarray, tau: list[float]) -> None:
    tau_a = np.array(tau)
    F = actuator_forces(BOOM, q, tau_a)
    Js = actuator_jacobian(BOOM, q)
    np.testing.assert_allclose(Js.T @ F, tau_a, atol=1e-6 * (1 + np.abs(tau_a).max()))
    # and ∂s/∂q is the finite-difference derivative of the actuator map
    h = 1e-6
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = h
        fd = (joints_to_actuators(BOOM, q + dq) - joints_to_actuators(BOOM, q - dq)) / (2 * h)
        np.testing.assert_allclose(Js[:, i], fd, atol=1e-7)


def test_actuator_ranges_cover_the_joint_ranges() -> None:
    smin, smax = actuator_ranges(BOOM)
    assert np.all(smax > smin)
    # prismatic: stroke equals joint range
    assert smax[2] - smin[2] == pytest.approx(BOOM.hi[2] - BOOM.lo[2])
    assert smax[6] - smin[6] == pytest.approx(BOOM.hi[6] - BOOM.lo[6])


def test_impossible_sensor_lengths_are_rejected() -> None:
    s = joints_to_actuators(BOOM, BOOM.pref)
    bad = s.copy()
    bad[4] = 5.0  # longer than a + b of the tilt cylinder
    with pytest.raises(ParameterError, match="tilt"):
        actuators_to_joints(BOOM, bad)
    bad = s.copy()
    bad[0], bad[1] = 0.1, 9.0
    with pytest.raises(ParameterError):
        actuators_to_joints(BOOM, bad)


def test_wrong_shape_or_non_finite_vectors_name_the_argument() -> None:
    # regression: actuators_to_joints / actuator_forces / actuator_jacobian raised numpy's
    # "cannot reshape array of size 8 into shape (7,)" ValueError
    q = BOOM.pref
    for call, key in (
        (lambda: actuators_to_joints(BOOM, np.zeros(8)), "s"),
        (lambda: actuators_to_joints(BOOM, joints_to_actuators(BOOM, q), q_guess=[0.0]), "q_guess"),
        (lambda: actuator_forces(BOOM, q, np.zeros(6)), "tau"),
        (lambda: actuator_jacobian(BOOM, np.full(7, np.nan)), "q"),
    ):
        with pytest.raises(ParameterError) as ei:
            call()
        assert ei.value.key == key
        assert "7 finite" in ei.value.allowed
