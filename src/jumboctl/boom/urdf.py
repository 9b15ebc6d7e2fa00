"""The boom and the whole carrier as URDF (ROS Unified Robot Description Format), primitives only.

Source of the format: the ROS URDF XML specification (wiki.ros.org/urdf/XML: robot, link,
joint; a joint's child frame is ``T_parent · T_origin(xyz, rpy) · motion(q)``, with
``rpy`` the fixed-axis roll-pitch-yaw R = Rz(yaw)·Ry(pitch)·Rx(roll), a revolute joint
rotating by q about ``axis``, a prismatic one translating by q along it). The kinematic chain
is jumboctl.boom._kinematics' elementary transform sequence (jumbo_domain.md §4.2)

    T_B→tool(q) = Rz(q1)·Ry(−q2)·Tx(L_b+q3)·Rx(q4)·Ry(−q5)·Rz(q6)·Tz(−a_f)·Tx(l_f+q7)

written joint by joint (`boom_chain`): each joint's origin is a pure translation (the
constant parts L_b and (l_f, 0, −a_f)), its axis a unit vector of its parent frame (−y for
the two Ry(−q) joints). Link ``{prefix}{frame}`` is kinematic frame k of jumboctl.boom._model
(0 base .. 7 feed beam, origin = feed front = collar point); with ``drill_joint`` an eighth,
prismatic joint ``drill_travel`` (0 .. travel_max along the feed) carries the rock drill, whose
frame origin is the bit tip; ``{prefix}bit_tip`` is a fixed frame there (without the joint:
at the collar, travel 0). Masses: every body of the boom data set is a fixed child link with
its mass at its CoM (point masses, as jumboctl's dynamics; rotational inertia only when given,
e.g. `slender_link_inertias`). Visuals and collisions: the same boxes and cylinders sized
from the geometry (`boom_shapes`, shared with the HMI's 3D view; drawing estimates [E]: the
control program's collision model is jumboctl.boom.geometry's capsules). Joint ``velocity``:
the joint's speed with its own actuator(s) at their v_max at the preferred pose, when a rig
data set is given (else 0); ``effort`` 0: jumboctl models the hydraulic actuators, not joint
torque limits.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from jumboctl.boom._model import JOINT_NAMES, JOINT_TYPES, Boom
from jumboctl.errors import ParameterError

#: Link names of the eight kinematic frames (jumboctl.boom._model), without the prefix.
FRAME_LINKS: tuple[str, ...] = (
    "base",
    "swing",
    "boom",
    "telescope",
    "wrist_roll",
    "wrist_tilt",
    "cradle",
    "feed",
)
_FRAME_NAMES = ("boom base section", "telescope", "wrist and feed cradle", "feed beam")


@dataclass(frozen=True)
class ChainJoint:
    """One joint of the chain: child frame = parent · Trans(xyz) · motion(q about/along axis)."""

    name: str
    type: str  # "revolute" | "prismatic"
    parent: str  # link name without the prefix
    child: str
    xyz: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float  # rad | m
    upper: float


@dataclass(frozen=True)
class Shape:
    """A primitive in a link's frame: box (size) or cylinder (radius, length) along local x."""

    link: str
    kind: str  # "box" | "cylinder"
    center: tuple[float, float, float]
    size: tuple[float, float, float]  # box: (lx, ly, lz); cylinder: (length, 2r, 2r)
    material: str


def boom_chain(boom: Boom, drill_joint: bool = True) -> list[ChainJoint]:
    """The boom's joints in order (7, or 8 with the drill travel), limits in SI from the data."""
    L_b, a_f, l_f = (float(v) for v in boom.params.geo)
    xyz = [
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0),
        (L_b, 0.0, 0.0),
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0),
        (l_f, 0.0, -a_f),
    ]
    axes = [
        (0.0, 0.0, 1.0),
        (0.0, -1.0, 0.0),
        (1.0, 0.0, 0.0),
        (1.0, 0.0, 0.0),
        (0.0, -1.0, 0.0),
        (0.0, 0.0, 1.0),
        (1.0, 0.0, 0.0),
    ]
    out = [
        ChainJoint(
            JOINT_NAMES[i],
            JOINT_TYPES[i],
            FRAME_LINKS[i],
            FRAME_LINKS[i + 1],
            xyz[i],
            axes[i],
            float(boom.lo[i]),
            float(boom.hi[i]),
        )
        for i in range(7)
    ]
    if drill_joint:
        travel = float(boom.params.drill[3])
        out.append(
            ChainJoint(
                "drill_travel",
                "prismatic",
                "feed",
                "drill",
                (0.0, 0.0, 0.0),
                (1.0, 0.0, 0.0),
                0.0,
                travel,
            )
        )
    return out


def boom_shapes(boom: Boom) -> list[Shape]:
    """Primitive geometry of the boom in its link frames (m; drawing estimates [E])."""
    g = boom.spec.geometry
    L_b, a_f, f_len = g.boom_length_m, g.feed_offset_m, g.feed_length_m
    tele = float(boom.hi[2]) + 0.5  # overlaps the base section by 0.5 m at full stroke
    behind, above = float(boom.params.drill[1]), float(boom.params.drill[2])
    return [
        Shape("base", "box", (0.0, 0.0, 0.0), (0.6, 0.7, 0.6), "carrier"),
        Shape("swing", "cylinder", (0.0, 0.0, 0.0), (0.5, 0.45, 0.45), "joint"),
        Shape("boom", "cylinder", (L_b / 2.0, 0.0, 0.0), (L_b, 0.36, 0.36), "boom"),
        Shape("telescope", "cylinder", (-tele / 2.0, 0.0, 0.0), (tele, 0.28, 0.28), "boom"),
        Shape("wrist_roll", "cylinder", (0.0, 0.0, 0.0), (0.35, 0.34, 0.34), "joint"),
        Shape("cradle", "box", (0.0, 0.0, -a_f / 2.0), (0.5, 0.3, max(a_f, 0.1)), "joint"),
        Shape("feed", "box", (-f_len / 2.0, 0.0, -0.15), (f_len, 0.25, 0.18), "feed"),
        Shape("drill", "box", (-behind, 0.0, above), (0.9, 0.32, 0.32), "drill"),
        Shape("drill", "cylinder", (-behind / 2.0, 0.0, 0.0), (behind, 0.05, 0.05), "rod"),
    ]


MATERIALS: dict[str, tuple[float, float, float, float]] = {
    "carrier": (0.35, 0.37, 0.40, 1.0),
    "joint": (0.20, 0.20, 0.22, 1.0),
    "boom": (0.95, 0.75, 0.10, 1.0),
    "feed": (0.55, 0.58, 0.62, 1.0),
    "drill": (0.80, 0.25, 0.15, 1.0),
    "rod": (0.75, 0.75, 0.78, 1.0),
}


def joint_speed_limits(boom: Boom, rig: Any) -> dict[str, float]:
    """Joint speed limits (rad/s or m/s) from a rig data set's actuator v_max (jumboctl.rig).

    q̇_j = min_i v_max,i·ratio_i / |∂s_i/∂q_j| over the actuators i that move joint j
    (∂s/∂q: `actuator_jacobian` at the preferred pose): joint j alone moving, its actuators
    at their speed limit. The drill travel: v_max·ratio of the ``drill_travel`` actuator.
    """
    from jumboctl.boom._cylinders import ACTUATOR_NAMES, actuator_jacobian

    by_name = {a.name: a for a in rig.actuators}
    Js = actuator_jacobian(boom, boom.pref)
    out: dict[str, float] = {}
    for j, jn in enumerate(JOINT_NAMES):
        v = [
            by_name[an].drive.v_max * by_name[an].ratio / abs(Js[i, j])
            for i, an in enumerate(ACTUATOR_NAMES)
            if an in by_name and abs(Js[i, j]) > 1e-12
        ]
        out[jn] = float(min(v)) if v else 0.0
    if "drill_travel" in by_name:
        a = by_name["drill_travel"]
        out["drill_travel"] = float(a.drive.v_max * a.ratio)
    return out


# ---------------------------------------------------------------- XML


def _f(x: float) -> str:
    """Shortest exact text of a float (repr round-trips; -0 written as 0)."""
    x = float(x) + 0.0
    return repr(0.0 if x == 0.0 else x)


def _v(v: Sequence[float]) -> str:
    return " ".join(_f(x) for x in v)


def rpy_from_matrix(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw of a rotation matrix: R = Rz(yaw)·Ry(pitch)·Rx(roll)."""
    R = np.asarray(R, dtype=float)
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if math.hypot(R[0, 0], R[1, 0]) > 1e-12:
        roll = math.atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(R[1, 0], R[0, 0])
    else:  # gimbal lock: yaw absorbed into roll
        roll = math.atan2(-R[1, 2], R[1, 1])
        yaw = 0.0
    return roll, pitch, yaw


def _origin(parent: ET.Element, xyz: Sequence[float], rpy: Sequence[float] = (0, 0, 0)) -> None:
    ET.SubElement(parent, "origin", xyz=_v(xyz), rpy=_v(rpy))


def _geometry(parent: ET.Element, s: Shape) -> None:
    geo = ET.SubElement(parent, "geometry")
    if s.kind == "box":
        ET.SubElement(geo, "box", size=_v(s.size))
    else:  # URDF cylinders lie along local z: turned onto x by pitch pi/2
        ET.SubElement(geo, "cylinder", radius=_f(s.size[1] / 2.0), length=_f(s.size[0]))


def _add_shape(link: ET.Element, s: Shape) -> None:
    rpy = (0.0, 0.0, 0.0) if s.kind == "box" else (0.0, math.pi / 2.0, 0.0)
    vis = ET.SubElement(link, "visual")
    _origin(vis, s.center, rpy)
    _geometry(vis, s)
    ET.SubElement(vis, "material", name=f"jumboctl_{s.material}")
    col = ET.SubElement(link, "collision")
    _origin(col, s.center, rpy)
    _geometry(col, s)


def _inertial(link: ET.Element, mass: float, com: Sequence[float], I: np.ndarray | None) -> None:
    e = ET.SubElement(link, "inertial")
    _origin(e, com)
    ET.SubElement(e, "mass", value=_f(mass))
    I = np.zeros((3, 3)) if I is None else np.asarray(I, dtype=float)
    ET.SubElement(
        e,
        "inertia",
        ixx=_f(I[0, 0]),
        ixy=_f(I[0, 1]),
        ixz=_f(I[0, 2]),
        iyy=_f(I[1, 1]),
        iyz=_f(I[1, 2]),
        izz=_f(I[2, 2]),
    )


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_") or "body"


def _check_name(name: str, key: str = "name") -> str:
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_\-]*", name or ""):
        raise ParameterError(key, name, "a name of letters, digits, '_' or '-' (URDF link prefix)")
    return name


def _check_T(T: Any, key: str) -> np.ndarray:
    a = np.asarray(T, dtype=float)
    if a.shape != (4, 4) or not np.all(np.isfinite(a)):
        raise ParameterError(key, np.ravel(a).tolist()[:16], "a finite 4x4 rigid transform")
    R = a[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0.0:
        raise ParameterError(key, R.tolist(), "a rotation (orthonormal, det +1) in a 4x4 transform")
    return a


def _add_boom(
    robot: ET.Element,
    boom: Boom,
    prefix: str,
    *,
    drill_joint: bool,
    inertia: np.ndarray | None,
    speeds: dict[str, float] | None,
) -> None:
    """The boom's links and joints into ``robot``, every name starting with ``prefix``."""
    from jumboctl.boom._dynamics import _body_table, n_bodies

    if inertia is not None:
        inertia = np.asarray(inertia, dtype=float)
        if inertia.shape != (n_bodies(boom), 3, 3):
            raise ParameterError("inertia", list(inertia.shape), f"({n_bodies(boom)}, 3, 3)")
    links = [*FRAME_LINKS, "drill"] if drill_joint else list(FRAME_LINKS)
    el = {k: ET.SubElement(robot, "link", name=prefix + k) for k in links}
    shapes = boom_shapes(boom)
    for s in shapes:
        if s.link == "drill" and not drill_joint:  # the drill fixed at travel 0: on the feed
            s = Shape("feed", s.kind, s.center, s.size, s.material)
        _add_shape(el[s.link], s)
    for j in boom_chain(boom, drill_joint):
        je = ET.SubElement(robot, "joint", name=prefix + j.name, type=j.type)
        ET.SubElement(je, "parent", link=prefix + j.parent)
        ET.SubElement(je, "child", link=prefix + j.child)
        _origin(je, j.xyz)
        ET.SubElement(je, "axis", xyz=_v(j.axis))
        vel = 0.0 if speeds is None else speeds.get(j.name, 0.0)
        ET.SubElement(
            je, "limit", lower=_f(j.lower), upper=_f(j.upper), effort="0", velocity=_f(vel)
        )
    # bodies: fixed child links carrying the masses (the drill last, in its own frame)
    frame, mass, com = _body_table(boom, 0.0)
    names = [b.name for b in boom.spec.bodies] + ["rock drill"]
    used: set[str] = set()
    for b in range(mass.size):
        k = int(frame[b])
        parent = FRAME_LINKS[k]
        c = com[b]
        if b == mass.size - 1 and drill_joint:  # in the drill frame: (−behind, 0, above)
            parent = "drill"
        slug = _slug(names[b])
        while slug in used or slug in links:
            slug += "_"
        used.add(slug)
        link = ET.SubElement(robot, "link", name=f"{prefix}{slug}_mass")
        _inertial(link, float(mass[b]), c, None if inertia is None else inertia[b])
        je = ET.SubElement(robot, "joint", name=f"{prefix}{slug}_fixed", type="fixed")
        ET.SubElement(je, "parent", link=prefix + parent)
        ET.SubElement(je, "child", link=f"{prefix}{slug}_mass")
        _origin(je, (0.0, 0.0, 0.0))
    ET.SubElement(robot, "link", name=prefix + "bit_tip")
    je = ET.SubElement(robot, "joint", name=prefix + "bit_tip_fixed", type="fixed")
    ET.SubElement(je, "parent", link=prefix + ("drill" if drill_joint else "feed"))
    ET.SubElement(je, "child", link=prefix + "bit_tip")
    _origin(je, (0.0, 0.0, 0.0))


def _robot(name: str) -> ET.Element:
    robot = ET.Element("robot", name=name)
    robot.append(ET.Comment(" written by jumboctl.boom.urdf; SI units (m, rad, kg) "))
    for mname, rgba in MATERIALS.items():
        m = ET.SubElement(robot, "material", name=f"jumboctl_{mname}")
        ET.SubElement(m, "color", rgba=_v(rgba))
    return robot


def _text(robot: ET.Element) -> str:
    ET.indent(robot, space="  ")
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(robot, "unicode") + "\n"


def _mount(robot: ET.Element, parent: str, child: str, jname: str, T: np.ndarray) -> None:
    je = ET.SubElement(robot, "joint", name=jname, type="fixed")
    ET.SubElement(je, "parent", link=parent)
    ET.SubElement(je, "child", link=child)
    _origin(je, T[:3, 3], rpy_from_matrix(T[:3, :3]))


def boom_urdf(
    boom: Boom,
    name: str = "boom",
    base_T: Any = None,
    *,
    drill_joint: bool = True,
    inertia: np.ndarray | None = None,
    rig: Any = None,
) -> str:
    """One boom as a URDF document (module docstring); links and joints prefixed ``{name}_``.

    base_T: the boom base frame B in a parent frame (4, 4); None: the base link is the root.
    Otherwise the root is link ``world`` and a fixed joint ``{name}_mount`` places B in it.
    drill_joint: the drill travel as a prismatic joint (else the drill sits at the collar);
    inertia: per-body rotational inertia (nb, 3, 3) kg·m² (jumboctl.boom._dynamics), None for
    point masses; rig: a RigConfig whose actuator speeds give the joint velocity limits.
    """
    _check_name(name)
    robot = _robot(name)
    speeds = None if rig is None else joint_speed_limits(boom, rig)
    if base_T is not None:
        T = _check_T(base_T, "base_T")
        ET.SubElement(robot, "link", name="world")
        _mount(robot, "world", f"{name}_base", f"{name}_mount", T)
    _add_boom(robot, boom, f"{name}_", drill_joint=drill_joint, inertia=inertia, speeds=speeds)
    return _text(robot)


def assembly_urdf(
    name: str,
    booms: Sequence[tuple[str, Boom, Any]],
    body: tuple[Sequence[float], Sequence[float]] | None = None,
    *,
    drill_joint: bool = True,
    rigs: Sequence[Any] | None = None,
) -> str:
    """Several booms on one carrier: root link ``carrier`` (the rig frame R), the carrier body
    as a box (``body`` = (size (3,), centre (3,)) m, or None), and each (boom name, Boom,
    base_T in R) mounted by a fixed joint ``{boom}_mount``; every boom's names prefixed
    ``{boom}_``. rigs: one RigConfig per boom for the joint speed limits (or None)."""
    _check_name(name)
    if not booms:
        raise ParameterError("booms", 0, "at least one boom")
    names = [_check_name(b[0], f"booms[{i}].name") for i, b in enumerate(booms)]
    if len(set(names)) != len(names):
        raise ParameterError("booms.name", names, "unique boom names")
    robot = _robot(name)
    carrier = ET.SubElement(robot, "link", name="carrier")
    if body is not None:
        size, center = (np.asarray(v, dtype=float).reshape(3) for v in body)
        if not (np.all(np.isfinite(size)) and np.all(size > 0) and np.all(np.isfinite(center))):
            raise ParameterError(
                "body", [size.tolist(), center.tolist()], "size > 0, finite centre"
            )
        _add_shape(carrier, Shape("carrier", "box", tuple(center), tuple(size), "carrier"))
    for i, (bname, boom, T) in enumerate(booms):
        Ti = _check_T(T, f"booms[{i}].base_T")
        speeds = None if rigs is None else joint_speed_limits(boom, rigs[i])
        _mount(robot, "carrier", f"{bname}_base", f"{bname}_mount", Ti)
        _add_boom(robot, boom, f"{bname}_", drill_joint=drill_joint, inertia=None, speeds=speeds)
    return _text(robot)


def carrier_urdf(carrier: Any, *, drill_joint: bool = True) -> str:
    """The whole carrier (a jumboctl.rig CarrierConfig) as URDF: `assembly_urdf` of its booms
    at their base transforms, its body box, each boom's joint speeds from its rig data set."""
    booms = [
        (b.name, carrier.boom_model(i), carrier.base_T(i)) for i, b in enumerate(carrier.booms)
    ]
    body = None
    if getattr(carrier, "body", None) is not None:
        body = (carrier.body.size_m, carrier.body.center_m)
    rigs = [carrier.rig_config(i) for i in range(len(carrier.booms))]
    return assembly_urdf(_slug(carrier.name), booms, body, drill_joint=drill_joint, rigs=rigs)


def geometry_view(boom: Boom, name: str = "boom", base_T: Any = None) -> dict[str, Any]:
    """The boom's chain and shapes as JSON-able data (the HMI's 3D view draws from it)."""
    T = np.eye(4) if base_T is None else _check_T(base_T, "base_T")
    return {
        "name": name,
        "base_T": T.tolist(),
        "pivot_height_m": boom.pivot_height,
        "joints": [
            {
                "name": j.name,
                "type": j.type,
                "parent": j.parent,
                "child": j.child,
                "xyz": list(j.xyz),
                "axis": list(j.axis),
                "lower": j.lower,
                "upper": j.upper,
            }
            for j in boom_chain(boom, drill_joint=True)
        ],
        "shapes": [
            {
                "link": s.link,
                "kind": s.kind,
                "center": list(s.center),
                "size": list(s.size),
                "color": list(MATERIALS[s.material]),
                "material": s.material,
            }
            for s in boom_shapes(boom)
        ],
    }
