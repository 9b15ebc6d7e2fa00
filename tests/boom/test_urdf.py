"""URDF export: well-formed per an independent parser, and Pinocchio's kinematics and dynamics of
the exported file equal jumboctl's (fk, frames, gravity torque, joint inertia) to 1e-9."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin  # dev extra "pin": the oracle
import pytest
from urdf_parser_py.urdf import URDF  # dev extra: the ROS URDF parser, independent of ours

from jumboctl.boom import fk, frames, gravity_torque, joint_inertia, load_boom
from jumboctl.boom._dynamics import rigid_body_forces, slender_link_inertias
from jumboctl.boom._kinematics import rot_x, rot_y, rot_z, trans
from jumboctl.boom._loads import GRAVITY
from jumboctl.boom._model import JOINT_NAMES, JOINT_TYPES
from jumboctl.boom.urdf import (
    FRAME_LINKS,
    assembly_urdf,
    boom_urdf,
    geometry_view,
    rpy_from_matrix,
)
from jumboctl.errors import ParameterError
from jumboctl.rig import load_rig

BOOM = load_boom()
TOL = 1e-9
N_Q = 40  # random joint vectors per model


@pytest.fixture(scope="module")
def text() -> str:
    return boom_urdf(BOOM, "b", rig=load_rig()[0])


def _random_q(rng: np.random.Generator, boom=BOOM) -> tuple[np.ndarray, float]:
    return rng.uniform(boom.lo, boom.hi), float(rng.uniform(0.0, boom.params.drill[3]))


def _model(text: str) -> tuple[pin.Model, pin.Data]:
    m = pin.buildModelFromXML(text)
    m.gravity = pin.Motion(np.r_[GRAVITY, 0.0, 0.0, 0.0])  # jumboctl's g0 = 9.80665 m/s²
    return m, m.createData()


def test_independent_parser_reads_joints_limits_and_masses(text: str) -> None:
    robot = URDF.from_xml_string(text)
    joints = {j.name: j for j in robot.joints}
    for i, name in enumerate(JOINT_NAMES):
        j = joints[f"b_{name}"]
        assert j.type == JOINT_TYPES[i]
        assert j.limit.lower == pytest.approx(BOOM.lo[i], abs=1e-15)
        assert j.limit.upper == pytest.approx(BOOM.hi[i], abs=1e-15)
        assert j.limit.velocity > 0.0  # from the rig's actuator speeds
        assert j.parent == f"b_{FRAME_LINKS[i]}" and j.child == f"b_{FRAME_LINKS[i + 1]}"
    assert joints["b_boom_lift"].axis == [0.0, -1.0, 0.0]  # Ry(-q2)
    assert joints["b_drill_travel"].limit.upper == pytest.approx(BOOM.params.drill[3])
    assert robot.get_root() == "b_base"
    total = sum(lk.inertial.mass for lk in robot.links if lk.inertial is not None)
    assert total == pytest.approx(BOOM.params.body_mass.sum() + BOOM.params.drill[0])
    # every link reachable from the root, each with one parent: a tree
    assert len(robot.links) == len(robot.joints) + 1
    assert {lk.name for lk in robot.links} == {robot.get_root()} | {j.child for j in robot.joints}


def test_pinocchio_fk_of_the_urdf_equals_jumboctl_every_frame(text: str) -> None:
    """Every joint frame (oMi), the feed frame and the bit tip against frames()/fk() to 1e-9."""
    m, d = _model(text)
    assert m.nq == 8
    ids = {k: m.getJointId(f"b_{n}") for k, n in enumerate(JOINT_NAMES, start=1)}
    f_feed, f_tip = m.getFrameId("b_feed"), m.getFrameId("b_bit_tip")
    rng = np.random.default_rng(23)
    for _ in range(N_Q):
        q, travel = _random_q(rng)
        pin.framesForwardKinematics(m, d, np.r_[q, travel])
        T = frames(BOOM, q)
        for k, jid in ids.items():
            np.testing.assert_allclose(d.oMi[jid].homogeneous, T[k], atol=TOL)
        np.testing.assert_allclose(d.oMf[f_feed].homogeneous, T[7], atol=TOL)
        np.testing.assert_allclose(d.oMf[f_tip].translation, fk(BOOM, q, travel).bit, atol=TOL)


@pytest.mark.parametrize("with_inertia", [False, True])
def test_pinocchio_dynamics_of_the_urdf_equal_jumboctl(with_inertia: bool) -> None:
    """The file's masses: Pinocchio's gravity and CRBA (drill joint locked) equal jumboctl's."""
    inert = slender_link_inertias(BOOM) if with_inertia else None
    m, d = _model(boom_urdf(BOOM, "b", inertia=inert))
    rng = np.random.default_rng(5)
    for _ in range(4):
        q, travel = _random_q(rng)
        qq = np.r_[q, travel]
        g = pin.computeGeneralizedGravity(m, d, qq)[:7]
        M = pin.crba(m, d, qq)
        M = (np.triu(M) + np.triu(M, 1).T)[:7, :7]
        np.testing.assert_allclose(g, -gravity_torque(BOOM, q, travel), rtol=1e-12, atol=1e-7)
        want = rigid_body_forces(BOOM, q, np.zeros(7), np.zeros(7), travel, inertia=inert).M
        if not with_inertia:
            np.testing.assert_allclose(want, joint_inertia(BOOM, q, travel), rtol=1e-12, atol=1e-7)
        np.testing.assert_allclose(M, want, rtol=1e-12, atol=1e-7)


def _T(x: float, y: float, z: float, yaw: float, pitch: float = 0.0, roll: float = 0.0):
    return trans(x, y, z) @ rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)


def test_carrier_assembly_every_boom_tip_in_the_carrier_frame() -> None:
    """Three booms at their mounts: each boom's joint frames and bit tip = base_T · jumboctl's."""
    mounts = {
        "left": _T(0.5, 1.1, 1.8, 0.12),
        "right": _T(0.5, -1.1, 1.8, -0.12),
        "mid": _T(-0.2, 0.0, 2.6, 0.0, 0.05, -0.03),
    }
    text = assembly_urdf(
        "rig3", [(n, BOOM, T) for n, T in mounts.items()], body=((6.0, 2.4, 1.6), (-2.0, 0.0, 0.8))
    )
    robot = URDF.from_xml_string(text)
    assert robot.get_root() == "carrier"
    m, d = _model(text)
    assert m.nq == 8 * len(mounts)
    rng = np.random.default_rng(7)
    for _ in range(N_Q // 4):
        qs = {n: _random_q(rng) for n in mounts}
        qq = pin.neutral(m)
        for n, (q, travel) in qs.items():
            for k, jn in enumerate([*JOINT_NAMES, "drill_travel"]):
                qq[m.joints[m.getJointId(f"{n}_{jn}")].idx_q] = np.r_[q, travel][k]
        pin.framesForwardKinematics(m, d, qq)
        for n, (q, travel) in qs.items():
            T = mounts[n] @ frames(BOOM, q)
            for k, jn in enumerate(JOINT_NAMES, start=1):
                np.testing.assert_allclose(
                    d.oMi[m.getJointId(f"{n}_{jn}")].homogeneous, T[k], atol=TOL
                )
            tip = mounts[n][:3, :3] @ fk(BOOM, q, travel).bit + mounts[n][:3, 3]
            np.testing.assert_allclose(
                d.oMf[m.getFrameId(f"{n}_bit_tip")].translation, tip, atol=TOL
            )


def test_boom_on_a_base_transform_and_without_the_drill_joint() -> None:
    T = _T(1.0, -2.0, 1.8, 0.4, 0.1, 0.2)
    m, d = _model(boom_urdf(BOOM, "x", T, drill_joint=False))
    assert m.nq == 7
    q, _ = _random_q(np.random.default_rng(1))
    pin.framesForwardKinematics(m, d, q)
    tip = T[:3, :3] @ fk(BOOM, q).collar + T[:3, 3]
    np.testing.assert_allclose(d.oMf[m.getFrameId("x_bit_tip")].translation, tip, atol=TOL)


@pytest.mark.parametrize("angles", [(0.3, -0.7, 2.9), (-3.0, 0.2, -1.0), (0.5, math.pi / 2, 0.0)])
def test_rpy_from_matrix_round_trips(angles: tuple[float, float, float]) -> None:
    r, p, y = angles
    R = (rot_z(y) @ rot_y(p) @ rot_x(r))[:3, :3]
    r2, p2, y2 = rpy_from_matrix(R)
    np.testing.assert_allclose((rot_z(y2) @ rot_y(p2) @ rot_x(r2))[:3, :3], R, atol=1e-12)


def test_geometry_view_is_the_urdf_chain(text: str) -> None:
    """The HMI's 3D view draws from the same chain: its joints match the file's joints."""
    g = geometry_view(BOOM)
    root = ET.fromstring(text)
    by_name = {j.get("name"): j for j in root.findall("joint")}
    for j in g["joints"]:
        e = by_name[f"b_{j['name']}"]
        assert [float(v) for v in e.find("axis").get("xyz").split()] == j["axis"]
        assert [float(v) for v in e.find("origin").get("xyz").split()] == j["xyz"]
    assert {s["link"] for s in g["shapes"]} <= {*FRAME_LINKS, "drill"}


def test_bad_inputs_name_the_key() -> None:
    with pytest.raises(ParameterError, match="name"):
        boom_urdf(BOOM, "a b")
    with pytest.raises(ParameterError, match="base_T"):
        boom_urdf(BOOM, "b", np.diag([1.0, 1.0, -1.0, 1.0]))
    with pytest.raises(ParameterError, match=r"booms\.name"):
        assembly_urdf("r", [("a", BOOM, np.eye(4)), ("a", BOOM, np.eye(4))])
    with pytest.raises(ParameterError, match="inertia"):
        boom_urdf(BOOM, "b", inertia=np.zeros((2, 3, 3)))


@pytest.mark.parametrize("name", ["two_boom", "three_boom"])
def test_carrier_urdf_of_the_data_set_places_every_boom_at_its_base(name: str) -> None:
    """carrier_urdf: every boom of the carrier data set, each tip at base_T(i) · fk in R."""
    from jumboctl.boom.urdf import carrier_urdf
    from jumboctl.rig import load_carrier

    carrier, _ = load_carrier(name)
    text = carrier_urdf(carrier)
    robot = URDF.from_xml_string(text)
    assert robot.get_root() == "carrier"
    assert {f"{b.name}_mount" for b in carrier.booms} <= {j.name for j in robot.joints}
    m, d = _model(text)
    assert m.nq == 8 * len(carrier.booms)
    rng = np.random.default_rng(11)
    for _ in range(5):
        qq = pin.neutral(m)
        want = {}
        for i, b in enumerate(carrier.booms):
            boom = carrier.boom_model(i)
            q, travel = _random_q(rng, boom)
            for k, jn in enumerate([*JOINT_NAMES, "drill_travel"]):
                qq[m.joints[m.getJointId(f"{b.name}_{jn}")].idx_q] = np.r_[q, travel][k]
            T = carrier.base_T(i)
            want[b.name] = T[:3, :3] @ fk(boom, q, travel).bit + T[:3, 3]
        pin.framesForwardKinematics(m, d, qq)
        for bn, tip in want.items():
            np.testing.assert_allclose(
                d.oMf[m.getFrameId(f"{bn}_bit_tip")].translation, tip, atol=TOL
            )
