"""The geometric model: compiled capsule distances held equal to coal (the FCL successor) and
cross-checked against Pinocchio's GeometryModel (its own kinematic chain, coal capsules)."""

from __future__ import annotations

import math
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

from jumboctl.boom import RigPose
from jumboctl.boom.geometry import (
    PART_NAMES,
    CarrierGeometry,
    densify,
    profile_edges,
    segment_box_nb,
    segment_segment_nb,
)
from jumboctl.errors import ParameterError
from jumboctl.plan import TunnelProfile
from jumboctl.rig import load_carrier

PROFILE = TunnelProfile("horseshoe", 9.0, 7.0)


@pytest.fixture(scope="module")
def geo3() -> CarrierGeometry:
    c, _ = load_carrier("three_boom")
    return CarrierGeometry(c, PROFILE, RigPose(x=-7.0))


def _random_q(geo: CarrierGeometry, rng: np.random.Generator) -> np.ndarray:
    P = geo.booms[0].params
    return rng.uniform(P.lo, P.hi)


# ---- coal as the reference -------------------------------------------------------------------
def _coal_capsule(a: np.ndarray, b: np.ndarray, r: float) -> tuple[coal.Capsule, coal.Transform3s]:
    d = b - a
    L = float(np.linalg.norm(d))
    z = d / L
    x = np.cross(z, [1.0, 0.0, 0.0])
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    R = np.column_stack([x, np.cross(z, x), z])
    return coal.Capsule(r, L), coal.Transform3s(R, 0.5 * (a + b))


def _coal_distance(s1: object, T1: object, s2: object, T2: object) -> float:
    res = coal.DistanceResult()
    coal.distance(s1, T1, s2, T2, coal.DistanceRequest(), res)
    return float(res.min_distance)


def test_segment_kernels_equal_coal() -> None:
    rng = np.random.default_rng(1)
    box = coal.Box(2.0, 1.0, 3.0)
    Tb = coal.Transform3s(np.eye(3), np.array([0.5, -1.0, 2.0]))
    lo, hi = np.array([-0.5, -1.5, 0.5]), np.array([1.5, -0.5, 3.5])
    for _ in range(300):
        p1, q1, p2, q2 = rng.normal(0.0, 3.0, (4, 3))
        c1, T1 = _coal_capsule(p1, q1, 0.1)
        c2, T2 = _coal_capsule(p2, q2, 0.1)
        d_ref = _coal_distance(c1, T1, c2, T2)
        if d_ref > 1e-3:
            assert segment_segment_nb(p1, q1, p2, q2) - 0.2 == pytest.approx(d_ref, abs=1e-6)
        d_box = _coal_distance(c1, T1, box, Tb)
        if d_box > 1e-3:
            assert segment_box_nb(p1, q1, lo, hi) - 0.1 == pytest.approx(d_box, abs=1e-6)
    # parallel and degenerate segments
    a = np.zeros(3)
    assert segment_segment_nb(a, np.array([1.0, 0, 0]), np.array([0.5, 1, 0]),
                              np.array([3.0, 1, 0])) == pytest.approx(1.0)  # fmt: skip
    assert segment_segment_nb(a, a, np.array([2.0, 0, 0]), np.array([2.0, 0, 0])) == 2.0
    assert segment_box_nb(np.array([0.0, -1, 1]), np.array([1.0, -1, 1]), lo, hi) == 0.0


def test_random_poses_equal_coal(geo3: CarrierGeometry) -> None:
    """The compiled query on random poses of three booms equals coal's capsule-capsule and
    capsule-box distances, and the tunnel distance equals coal's capsule-halfspace distances
    (one halfspace per profile edge: the wall beyond it)."""
    rng = np.random.default_rng(7)
    g = geo3
    lo, hi = g.body_lo, g.body_hi
    box = coal.Box(*(hi - lo))
    Tb = coal.Transform3s(np.eye(3), 0.5 * (lo + hi))
    T_NR = g.T_NR
    walls = [coal.Halfspace(np.array([0.0, e[0], e[1]]), -e[2]) for e in g.edges]
    checked = 0
    for _ in range(25):
        qs = [_random_q(g, rng) for _ in range(3)]
        travels = rng.uniform(0.0, 4.0, 3)
        prox = g.distances(qs, travels)
        caps = [g.capsules(i, qs[i], travels[i]) for i in range(3)]
        segs = g.segments(qs, travels)
        for i in range(3):  # reference capsules == compiled end points
            for k, c in enumerate(caps[i]):
                assert np.allclose(segs[i, k, 0], c.a, atol=1e-12)
                assert np.allclose(segs[i, k, 1], c.b, atol=1e-12)
        cc = [[_coal_capsule(c.a, c.b, c.radius) for c in caps[i]] for i in range(3)]
        for i in range(3):
            for j in range(i):
                d = min(_coal_distance(*cc[i][a], *cc[j][b]) for a in range(4) for b in range(4))
                m = min(prox.per_boom_m[i], prox.per_boom_m[j])
                if d > 1e-3:
                    assert g._bb[i, j] == pytest.approx(d, abs=1e-6)
                    checked += 1
                else:
                    assert g._bb[i, j] < 2e-3 and m < 2e-3
            d_body = min(_coal_distance(*cc[i][a], box, Tb) for a in (1, 2, 3))
            if d_body > 1e-3:
                assert prox.per_boom_body_m[i] == pytest.approx(d_body, abs=1e-6)
            d_t = math.inf
            for c in caps[i]:
                a_n = T_NR[:3, :3] @ c.a + T_NR[:3, 3]
                b_n = T_NR[:3, :3] @ c.b + T_NR[:3, 3]
                cap, Tc = _coal_capsule(a_n, b_n, c.radius)
                d_t = min(d_t, min(_coal_distance(cap, Tc, w, coal.Transform3s()) for w in walls))
            if d_t > 1e-3:
                assert prox.per_boom_tunnel_m[i] == pytest.approx(d_t, abs=1e-6)
    assert checked > 30
    assert prox.pair is not None and prox.pair[2] in PART_NAMES


def test_tunnel_distance_matches_the_profile() -> None:
    """A point capsule's tunnel distance is the profile's own distance_inside (to 0.5 mm)."""
    edges = profile_edges(PROFILE)
    from jumboctl.boom.geometry import point_profile_nb

    rng = np.random.default_rng(3)
    for _ in range(200):
        y, z = rng.uniform(-4.4, 4.4), rng.uniform(0.05, 6.9)
        ref = PROFILE.distance_inside(y, z)
        if ref > 0.0:
            d, _k = point_profile_nb(y, z, edges)
            assert d == pytest.approx(ref, abs=5e-4)


def _pin_boom(model: pin.Model, geom: pin.GeometryModel, g: CarrierGeometry, i: int,
              q: np.ndarray, travel: float) -> None:  # fmt: skip
    """Boom i as a Pinocchio chain (its own joint models: RZ, revolute about -y, PX, RX, -y,
    RZ, PX) with coal capsules on its links, for the telescope q3, feed q7 and travel given."""
    boom = g.booms[i]
    L_b, a_f, l_f = boom.params.geo
    fl, cb, ca, dl, lift = g.shapes[i]
    B = g.Ts[i]
    parent = 0
    joints = [
        (pin.JointModelRZ(), pin.SE3(B[:3, :3], B[:3, 3])),
        (pin.JointModelRevoluteUnaligned(0.0, -1.0, 0.0), pin.SE3.Identity()),
        (pin.JointModelPX(), pin.SE3(np.eye(3), np.array([L_b, 0.0, 0.0]))),
        (pin.JointModelRX(), pin.SE3.Identity()),
        (pin.JointModelRevoluteUnaligned(0.0, -1.0, 0.0), pin.SE3.Identity()),
        (pin.JointModelRZ(), pin.SE3.Identity()),
        (pin.JointModelPX(), pin.SE3(np.eye(3), np.array([l_f, 0.0, -a_f]))),
    ]
    ids = []
    for k, (jm, place) in enumerate(joints):
        parent = model.addJoint(parent, jm, place, f"b{i}_j{k}")
        ids.append(parent)
    r = g.radii

    def capsule_along_x(x0: float, x1: float, z: float = 0.0) -> pin.SE3:
        Ry = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # z -> x
        return pin.SE3(Ry, np.array([0.5 * (x0 + x1), 0.0, z]))

    ext = L_b + q[2]
    feed = l_f + q[6]
    objs = [
        ("boom", ids[2], capsule_along_x(-ext, 0.0), coal.Capsule(r[0], ext)),
        ("cradle", ids[5], pin.SE3(np.eye(3), np.array([0.0, 0.0, -0.5 * (a_f - lift)])),
         coal.Capsule(r[1], a_f - lift)),
        ("feed", ids[6], capsule_along_x(-fl, 0.0), coal.Capsule(r[2], fl)),
        ("drill", ids[6], capsule_along_x(travel - cb - 0.5 * dl, travel - cb + 0.5 * dl, ca),
         coal.Capsule(r[3], dl)),
    ]  # fmt: skip
    del feed
    for name, jid, place, shape in objs:
        geom.addGeometryObject(pin.GeometryObject(f"b{i}_{name}", jid, jid, place, shape))


def test_cross_check_pinocchio_geometry_model(geo3: CarrierGeometry) -> None:
    """Three booms built as one Pinocchio model (its forward kinematics, coal capsules,
    GeometryModel collision pairs, computeDistances): the boom-boom minimum equals ours."""
    g = geo3
    rng = np.random.default_rng(11)
    n_cmp = 0
    for _ in range(6):
        qs = [_random_q(g, rng) for _ in range(3)]
        travels = rng.uniform(0.0, 4.0, 3)
        model = pin.Model()
        geom = pin.GeometryModel()
        for i in range(3):
            _pin_boom(model, geom, g, i, qs[i], travels[i])
        for a in range(geom.ngeoms):
            for b in range(a):
                if geom.geometryObjects[a].name[:2] != geom.geometryObjects[b].name[:2]:
                    geom.addCollisionPair(pin.CollisionPair(b, a))
        data, gdata = model.createData(), pin.GeometryData(geom)
        q_pin = np.concatenate([[q[0], q[1], q[2], q[3], q[4], q[5], q[6]] for q in qs])
        pin.computeDistances(model, data, geom, gdata, q_pin)
        best: dict[tuple[int, int], float] = {}
        for k, cp in enumerate(geom.collisionPairs):
            i = int(geom.geometryObjects[cp.first].name[1])
            j = int(geom.geometryObjects[cp.second].name[1])
            key = (max(i, j), min(i, j))
            best[key] = min(best.get(key, math.inf), gdata.distanceResults[k].min_distance)
        g.distances(qs, travels)
        for (i, j), d in best.items():
            if d > 1e-3:
                assert g._bb[i, j] == pytest.approx(d, abs=1e-6)
                n_cmp += 1
    assert n_cmp >= 12


def test_path_clear_and_densify() -> None:
    c, _ = load_carrier("two_boom")
    g = CarrierGeometry(c)
    q_park = np.array(c.rig_config(0).motion.q_park)
    qs = [q_park, q_park]
    ok, m = g.path_clear(0, np.array([q_park, q_park]), qs)
    assert ok and m > c.proximity.stop_distance_m
    toward = q_park.copy()
    toward[0] = -0.6  # the left boom swings right into the right boom
    ok, m = g.path_clear(0, np.array([q_park, toward]), qs)
    assert not ok and m < c.proximity.stop_distance_m
    d = densify(np.array([q_park, toward]), 0.01)
    assert np.max(np.abs(np.diff(d, axis=0))) <= 0.01 + 1e-12
    assert np.allclose(d[0], q_park) and np.allclose(d[-1], toward)


def test_tunnel_offset_moves_every_wall_out() -> None:
    c, _ = load_carrier("one_boom")
    q = np.array(c.rig_config(0).motion.q_park)
    g0 = CarrierGeometry(c, PROFILE, RigPose(x=-7.0))
    g1 = CarrierGeometry(c, PROFILE, RigPose(x=-7.0), tunnel_offset=0.15)
    d0 = g0.distances([q]).boom_tunnel_m
    assert g1.distances([q]).boom_tunnel_m == pytest.approx(d0 + 0.15, abs=1e-12)
    assert math.isinf(CarrierGeometry(c).distances([q]).boom_tunnel_m)


def test_four_booms_nothing_hard_codes_n(tmp_path: Path) -> None:
    """A four-boom carrier (the largest allowed): every pair measured, symmetric, and each
    boom's nearest distance the row minimum; a fifth boom is refused by the loader."""
    from jumboctl.rig._carrier import CARRIER_DIR

    text = (CARRIER_DIR / "two_boom.toml").read_text()
    extra = "".join(
        f'\n[[booms]]\nname = "b{k}"\nmount = {{ x = -0.2, y = {y}, z = 2.7 }}\npump = "pp_left"\n'
        for k, y in ((2, 0.6), (3, -0.6))
    )
    p = tmp_path / "four.toml"
    p.write_text(text + extra)
    c, _ = load_carrier(p)
    g = CarrierGeometry(c, PROFILE, RigPose(x=-8.0))
    rng = np.random.default_rng(5)
    qs = [_random_q(g, rng) for _ in range(4)]
    prox = g.distances(qs)
    bb = g._bb
    assert bb.shape == (4, 4) and np.allclose(bb, bb.T)
    assert np.allclose(prox.per_boom_m, bb.min(axis=1))
    assert prox.boom_boom_m == pytest.approx(bb.min())
    assert c.sharing(0) == [0, 2, 3]
    with pytest.raises(ParameterError):
        load_carrier(_write5(tmp_path, text + extra))


def _write5(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "five.toml"
    p.write_text(text + '\n[[booms]]\nname = "b4"\nmount = { x = -2.0, y = 0.0, z = 3.5 }\n'
                 'pump = "pp_left"\n')  # fmt: skip
    return p


def _face_geo() -> tuple[CarrierGeometry, CarrierGeometry]:
    from jumboctl.boom.geometry import FaceStep

    c, _ = load_carrier("one_boom")
    toes = np.array([[-0.5, 7.1, 0.2], [0.5, 7.1, 0.2], [4.6, 2.0, 0.1], [-4.6, 2.0, 0.1],
                     [0.0, -0.1, 0.1]])  # fmt: skip
    fs = FaceStep(0.0, 2.0, toes)
    return (CarrierGeometry(c, PROFILE, RigPose(x=-7.0), face_step=fs),
            CarrierGeometry(c, PROFILE, RigPose(x=-7.0)))  # fmt: skip


def test_face_step_segment_minimum_is_exact_and_tapers() -> None:
    """The wall moved out by the previous round's step near the face: a segment's distance
    (end points and breakpoints) equals the minimum over 4001 points along it; at the face a
    roof point gains the roof's step, 1 m behind half of it, beyond the zone nothing."""
    from jumboctl.boom.geometry import segment_tunnel_nb, tunnel_point_nb

    g, g0 = _face_geo()
    T_RN = np.linalg.inv(g.T_NR)

    def rig(x: float, y: float, z: float) -> np.ndarray:
        return T_RN[:3, :3] @ np.array([x, y, z]) + T_RN[:3, 3]

    rng = np.random.default_rng(3)
    for _ in range(40):
        a = rig(rng.uniform(-4, 1), rng.uniform(-4, 4), rng.uniform(0.2, 6.8))
        b = rig(rng.uniform(-4, 1), rng.uniform(-4, 4), rng.uniform(0.2, 6.8))
        d = segment_tunnel_nb(a, b, g.T_NR, g.edges, g.face)
        ts = np.linspace(0.0, 1.0, 4001)
        ref = min(tunnel_point_nb(a + t * (b - a), g.T_NR, g.edges, g.face) for t in ts)
        assert d <= ref + 1e-12 and d == pytest.approx(ref, abs=2e-4)
    top = [tunnel_point_nb(rig(x, 0.0, 6.5), g.T_NR, g.edges, g.face) for x in (0.0, -1.0, -3.0)]
    bare = tunnel_point_nb(rig(0.0, 0.0, 6.5), g0.T_NR, g0.edges, g0.face)
    assert top == pytest.approx([bare + 0.2, bare + 0.1, bare], abs=1e-9)
    with pytest.raises(ParameterError):
        from jumboctl.boom.geometry import FaceStep

        FaceStep(0.0, 0.0, np.zeros((1, 3)))


def test_path_clear_lets_a_boom_move_away_from_the_wall() -> None:
    """A path that starts inside the tunnel stop zone is clear if it gets no closer (moving
    away), and not if it goes on toward the wall."""
    c, _ = load_carrier("one_boom")
    g = CarrierGeometry(c, TunnelProfile("horseshoe", 6.0, 5.5), RigPose(x=-7.5))
    q = np.array(c.rig_config(0).motion.q_park, dtype=float)
    lifts = np.linspace(0.0, 0.95, 191)
    d = np.array([g.part_tunnel_distances(0, np.r_[q[0], L, q[2:]]).min() for L in lifts])
    t_stop = c.proximity.tunnel_stop_distance_m
    k = int(np.argmax(d < t_stop))  # the first lift closer than the stop distance
    assert k > 0 and d[k - 1] > d[k]
    near, far, nearer = (np.r_[q[0], lifts[j], q[2:]] for j in (k, 0, min(k + 20, 190)))
    assert g.path_clear(0, np.array([near, far]), [q])[0]
    assert not g.path_clear(0, np.array([near, nearer]), [q])[0]
