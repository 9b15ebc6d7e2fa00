"""Geometric model of the booms on a carrier: capsules, the carrier body, the tunnel; distances.

Parts of boom i (capsules: a segment a-b swept by a sphere of radius r; frames of
jumboctl.boom._kinematics, base frame B of boom i placed in the rig frame R by its mount):

==========  ============================================================  ===================
part        segment                                                       radius (data set)
==========  ============================================================  ===================
boom        root pivot o_2 -> wrist o_3 (base section and telescope)      boom_radius_m
cradle      wrist o_3 -> the feed beam below it, o_3 - (a_f - c) z_6      cradle_radius_m
feed        feed front o_7 -> o_7 - feed_length x_7 (the feed beam)       feed_radius_m
drill       the rock drill on the feed: centre o_7 + (travel - c_b) x_7   drill_radius_m
            + c_a z_7 (c_b, c_a the drill's CoM behind the bit / above
            the axis), length drill_length_m along x_7
==========  ============================================================  ===================

The cradle ends c = min(a_f, max(0, cradle_radius - feed_radius)) above the feed axis: it sits
on the feed beam and clamps it, so its capsule reaches no further beyond the feed axis than the
feed beam's own (before: to the axis, 0.06 m beyond the beam's far side with the defaults).

The carrier body is an axis-aligned box in R; the tunnel is the plan's profile
(jumboctl.plan.TunnelProfile, convex) extruded along the tunnel axis x_N, placed by the rig
pose. Distances (m; negative or zero: touching):

- capsule-capsule = segment-segment distance - r_1 - r_2 (closest points of two segments,
  Ericson, *Real-Time Collision Detection*, 2005, §5.1.9: the clamped solution of the 2x2 normal
  equations);
- capsule-box = segment-box distance - r: d²(t) = sum_k max(lo_k - p_k(t), 0, p_k(t) - hi_k)² is
  convex and piecewise quadratic in t (breakpoints where p_k(t) crosses a face plane); its
  minimum is found exactly piece by piece;
- capsule-tunnel = min over the polygon edges e of (n_e·p - c_e) at both end points - r: inside a
  convex polygon the distance to the boundary is the smallest distance to an edge's line, a
  minimum of affine functions, hence concave, so its minimum over a segment is at an end
  point (exact for the polygon; the outline's vertices lie on the true profile, so the polygon
  is inside it and the distance errs by at most the chord sag, < 0.5 mm for the defaults).
  Near the face the walls are further out (``face_step``): the previous round's perimeter holes
  were collared inside the profile and drilled outward (the look-out), so at the face plane
  x_face its toe line lies ``step`` outside the profile, and going back the half-casts come in
  to meet the profile ``zone`` m behind the face (`jumboctl.plan.face_step` takes both from the
  plan, the smallest over its perimeter holes). Behind the face, at s = x_face - x_N, the wall
  is the profile moved out by w(s) = step (1 - s/zone) (s < zone; step ahead of the face; 0
  beyond): an affine offset in s keeps each piece concave, so a segment's minimum is at its end
  points or where it crosses s = 0 or s = zone (all evaluated). Why it matters: the feed front
  is the collar point, inside the profile only by the plan's collar inset (0.1 m, less than the
  feed's radius); the wall it meets at the face is the previous round's toe line.

Pairs: every part of boom i with every part of boom j; the body with the cradle, feed and drill
(not with the boom part, whose root is mounted on the carrier); the tunnel with every part.
A boom's own parts are not checked against each other (the boom's joint limits keep them apart).

Two paths: `Capsule`s from the readable numpy frames (`capsules`) and the compiled kernel
(`carrier_distances_nb`, numba); the reference distances are the collision library coal
(tests/boom/test_geometry.py holds them equal, and cross-checks against Pinocchio's
GeometryModel).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numba import njit
from numpy.typing import NDArray

from jumboctl.boom._kinematics import frames, frames_into
from jumboctl.boom._placement import RigPose, homogeneous, rotation_hpr
from jumboctl.errors import ParameterError

if TYPE_CHECKING:
    from jumboctl.plan import TunnelProfile
    from jumboctl.rig._carrier import CarrierConfig

PART_NAMES: tuple[str, ...] = ("boom", "cradle", "feed", "drill")
N_PARTS = 4
#: parts checked against the carrier body (the boom part's root is mounted on it)
BODY_PARTS = np.array([False, True, True, True])
_OUTLINE_POINTS = 121  # profile outline points for the polygon (chord sag < 0.5 mm at r = 3 m)


@dataclass(frozen=True)
class Capsule:
    """A segment a-b (m, rig frame R) swept by a sphere of radius r (m); name: the part."""

    a: NDArray[np.float64]
    b: NDArray[np.float64]
    radius: float
    name: str


@dataclass(frozen=True)
class Proximity:
    """Minimum distances (m) of one query; inf where there is nothing to measure.

    boom_boom_m: min over all boom pairs; pair: (i, j, part of i, part of j) of that minimum
    (None with one boom); boom_body_m / body_part: booms vs the carrier body; boom_tunnel_m /
    boom_tunnel_part: (boom, part) nearest the tunnel wall (inf / None without a profile);
    per_boom_m (N,): each boom's distance to its nearest other boom; per_boom_body_m,
    per_boom_tunnel_m (N,): to the body and to the tunnel.
    """

    boom_boom_m: float
    pair: tuple[int, int, str, str] | None
    boom_tunnel_m: float
    boom_tunnel_part: tuple[int, str] | None
    boom_body_m: float
    body_part: tuple[int, str] | None
    per_boom_m: NDArray[np.float64]
    per_boom_body_m: NDArray[np.float64]
    per_boom_tunnel_m: NDArray[np.float64]

    def to_dict(self) -> dict[str, object]:
        """JSON-able form (SI; inf as None)."""

        def f(x: float) -> float | None:
            return None if not math.isfinite(x) else float(x)

        return {
            "boom_boom_m": f(self.boom_boom_m),
            "pair": None if self.pair is None else list(self.pair),
            "boom_body_m": f(self.boom_body_m),
            "body_part": None if self.body_part is None else list(self.body_part),
            "boom_tunnel_m": f(self.boom_tunnel_m),
            "boom_tunnel_part": None if self.boom_tunnel_part is None else list(
                self.boom_tunnel_part),
            "per_boom_m": [f(x) for x in self.per_boom_m],
            "per_boom_body_m": [f(x) for x in self.per_boom_body_m],
            "per_boom_tunnel_m": [f(x) for x in self.per_boom_tunnel_m],
        }  # fmt: skip


# ---------------------------------------------------------------- compiled kernels


@njit(cache=True, inline="always")
def _clamp01(x: float) -> float:
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)


@njit(cache=True)
def segment_segment_nb(
    p1: NDArray[np.float64], q1: NDArray[np.float64], p2: NDArray[np.float64],
    q2: NDArray[np.float64],
) -> float:  # fmt: skip
    """Distance (m) between segments p1-q1 and p2-q2 (Ericson 2005, §5.1.9)."""
    d1x, d1y, d1z = q1[0] - p1[0], q1[1] - p1[1], q1[2] - p1[2]
    d2x, d2y, d2z = q2[0] - p2[0], q2[1] - p2[1], q2[2] - p2[2]
    rx, ry, rz = p1[0] - p2[0], p1[1] - p2[1], p1[2] - p2[2]
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    eps = 1e-18
    if a <= eps and e <= eps:
        s = 0.0
        t = 0.0
    elif a <= eps:
        s = 0.0
        t = _clamp01(f / e)
    else:
        c = d1x * rx + d1y * ry + d1z * rz
        if e <= eps:
            t = 0.0
            s = _clamp01(-c / a)
        else:
            b = d1x * d2x + d1y * d2y + d1z * d2z
            den = a * e - b * b
            s = _clamp01((b * f - c * e) / den) if den > eps * a * e else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = _clamp01(-c / a)
            elif t > 1.0:
                t = 1.0
                s = _clamp01((b - c) / a)
    dx = rx + s * d1x - t * d2x
    dy = ry + s * d1y - t * d2y
    dz = rz + s * d1z - t * d2z
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True)
def segment_box_nb(
    p: NDArray[np.float64], q: NDArray[np.float64], lo: NDArray[np.float64],
    hi: NDArray[np.float64],
) -> float:  # fmt: skip
    """Distance (m) between segment p-q and the axis-aligned box [lo, hi] (module docstring:
    the convex piecewise-quadratic d²(t) minimised exactly between its breakpoints)."""
    br = np.empty(8)
    nb = 0
    br[nb] = 0.0
    nb += 1
    for k in range(3):
        dk = q[k] - p[k]
        if dk != 0.0:
            for w in (lo[k], hi[k]):
                t = (w - p[k]) / dk
                if 0.0 < t < 1.0:
                    br[nb] = t
                    nb += 1
    br[nb] = 1.0
    nb += 1
    br[:nb].sort()
    best = math.inf
    for m in range(nb - 1):
        t0 = br[m]
        t1 = br[m + 1]
        tm = 0.5 * (t0 + t1)
        # on this piece each axis is below lo, inside, or above hi throughout: quadratic
        aa = 0.0
        bb = 0.0
        cc = 0.0
        for k in range(3):
            dk = q[k] - p[k]
            x = p[k] + tm * dk
            if x < lo[k]:
                w = lo[k]
            elif x > hi[k]:
                w = hi[k]
            else:
                continue
            c0 = p[k] - w  # d_k(t) = c0 + dk t
            aa += dk * dk
            bb += 2.0 * c0 * dk
            cc += c0 * c0
        t = min(max(-bb / (2.0 * aa), t0), t1) if aa > 0.0 else t0
        v = aa * t * t + bb * t + cc
        if v < best:
            best = v
    return math.sqrt(max(best, 0.0))


@njit(cache=True)
def point_profile_nb(
    y: float, z: float, edges: NDArray[np.float64]
) -> tuple[float, int]:  # fmt: skip
    """Signed distance (m, > 0 inside) of (y, z) to a convex polygon given by its edge lines
    n_y y + n_z z + c >= 0 inside (unit normals), and the nearest edge."""
    best = math.inf
    kb = -1
    for k in range(edges.shape[0]):
        v = edges[k, 0] * y + edges[k, 1] * z + edges[k, 2]
        if v < best:
            best = v
            kb = k
    return best, kb


@njit(cache=True)
def tunnel_point_nb(
    p: NDArray[np.float64], T_NR: NDArray[np.float64], edges: NDArray[np.float64],
    face: NDArray[np.float64],
) -> float:  # fmt: skip
    """Distance (m, > 0 inside) of rig-frame point p to the tunnel wall: the profile polygon,
    each edge e moved out near the face by the previous round's step (module docstring):
    step_e·phi(s), phi = 1 for s <= 0, 1 - s/zone for 0 < s < zone, 0 beyond; s = x_face - x_N
    the distance behind the face. face = [x_face, zone, step_0 .. step_m-1] (m edges); zone <= 0
    (or a shorter array): the profile alone."""
    y = T_NR[1, 0] * p[0] + T_NR[1, 1] * p[1] + T_NR[1, 2] * p[2] + T_NR[1, 3]
    z = T_NR[2, 0] * p[0] + T_NR[2, 1] * p[1] + T_NR[2, 2] * p[2] + T_NR[2, 3]
    if face.shape[0] < 2 + edges.shape[0] or face[1] <= 0.0:
        d, _k = point_profile_nb(y, z, edges)
        return d
    x = T_NR[0, 0] * p[0] + T_NR[0, 1] * p[1] + T_NR[0, 2] * p[2] + T_NR[0, 3]
    s = face[0] - x
    phi = 1.0 if s <= 0.0 else (1.0 - s / face[1] if s < face[1] else 0.0)
    best = math.inf
    for k in range(edges.shape[0]):
        v = edges[k, 0] * y + edges[k, 1] * z + edges[k, 2] + face[2 + k] * phi
        if v < best:
            best = v
    return best


@njit(cache=True)
def segment_tunnel_nb(
    a: NDArray[np.float64], b: NDArray[np.float64], T_NR: NDArray[np.float64],
    edges: NDArray[np.float64], face: NDArray[np.float64],
) -> float:  # fmt: skip
    """Minimum of `tunnel_point_nb` over the segment a-b (exact: on each piece between the
    step's breakpoints s = 0 and s = zone it is a minimum of affine functions, concave, so the
    minimum is at an end point or a breakpoint)."""
    d = min(tunnel_point_nb(a, T_NR, edges, face), tunnel_point_nb(b, T_NR, edges, face))
    if face.shape[0] >= 2 + edges.shape[0] and face[1] > 0.0:
        xa = T_NR[0, 0] * a[0] + T_NR[0, 1] * a[1] + T_NR[0, 2] * a[2] + T_NR[0, 3]
        xb = T_NR[0, 0] * b[0] + T_NR[0, 1] * b[1] + T_NR[0, 2] * b[2] + T_NR[0, 3]
        if xb != xa:
            p = np.empty(3)
            for xw in (face[0], face[0] - face[1]):
                t = (xw - xa) / (xb - xa)
                if 0.0 < t < 1.0:
                    for r in range(3):
                        p[r] = a[r] + t * (b[r] - a[r])
                    d = min(d, tunnel_point_nb(p, T_NR, edges, face))
    return d


@njit(cache=True)
def boom_capsules_nb(
    q: NDArray[np.float64], travel: float, geo: NDArray[np.float64], T: NDArray[np.float64],
    shape: NDArray[np.float64], R: NDArray[np.float64], o: NDArray[np.float64],
    seg: NDArray[np.float64],
) -> None:  # fmt: skip
    """Fill seg (N_PARTS, 2, 3) with the end points (rig frame) of one boom's capsules.

    geo: boom params.geo (L_b, a_f, l_f); T: T_R<-B (4, 4); shape: [feed_length, drill CoM
    behind the bit, drill CoM above the axis, drill length, the cradle's end above the feed
    axis]; R (8, 3, 3), o (8, 3): scratch."""
    frames_into(q, geo, R, o)
    fl = shape[0]
    feed = geo[2] + q[6]
    pts = np.empty((N_PARTS, 2, 3))
    for r in range(3):
        x7 = R[7, r, 0]
        z7 = R[7, r, 2]
        pts[0, 0, r] = o[2, r]
        pts[0, 1, r] = o[3, r]
        pts[1, 0, r] = o[3, r]
        pts[1, 1, r] = o[7, r] - feed * x7 + shape[4] * z7
        pts[2, 0, r] = o[7, r]
        pts[2, 1, r] = o[7, r] - fl * x7
        c = o[7, r] + (travel - shape[1]) * x7 + shape[2] * z7
        pts[3, 0, r] = c - 0.5 * shape[3] * x7
        pts[3, 1, r] = c + 0.5 * shape[3] * x7
    for k in range(N_PARTS):
        for e in range(2):
            for r in range(3):
                seg[k, e, r] = (
                    T[r, 0] * pts[k, e, 0] + T[r, 1] * pts[k, e, 1] + T[r, 2] * pts[k, e, 2]
                    + T[r, 3]
                )  # fmt: skip


@njit(cache=True)
def carrier_distances_nb(
    segs: NDArray[np.float64], radii: NDArray[np.float64], body_lo: NDArray[np.float64],
    body_hi: NDArray[np.float64], body_parts: NDArray[np.bool_], T_NR: NDArray[np.float64],
    edges: NDArray[np.float64], bb: NDArray[np.float64], bb_part: NDArray[np.int64],
    body: NDArray[np.float64], body_part: NDArray[np.int64], tun: NDArray[np.float64],
    tun_part: NDArray[np.int64], face: NDArray[np.float64],
) -> None:  # fmt: skip
    """All distances of one query from the capsules segs (N, N_PARTS, 2, 3) (module docstring;
    face: [x_face, step, zone] of `segment_tunnel_nb`).

    bb (N, N): boom-boom minimum (inf on the diagonal), bb_part (N, N, 2) its parts; body (N),
    body_part (N); tun (N), tun_part (N) (inf / -1 if edges has no rows)."""
    n = segs.shape[0]
    for i in range(n):
        bb[i, i] = math.inf
        bb_part[i, i, 0] = -1
        bb_part[i, i, 1] = -1
        for j in range(i):
            best = math.inf
            pi = -1
            pj = -1
            for a in range(N_PARTS):
                for b in range(N_PARTS):
                    d = (
                        segment_segment_nb(segs[i, a, 0], segs[i, a, 1], segs[j, b, 0],
                                           segs[j, b, 1]) - radii[a] - radii[b]
                    )  # fmt: skip
                    if d < best:
                        best = d
                        pi = a
                        pj = b
            bb[i, j] = best
            bb[j, i] = best
            bb_part[i, j, 0] = pi
            bb_part[i, j, 1] = pj
            bb_part[j, i, 0] = pj
            bb_part[j, i, 1] = pi
        best = math.inf
        pb = -1
        for a in range(N_PARTS):
            if body_parts[a]:
                d = segment_box_nb(segs[i, a, 0], segs[i, a, 1], body_lo, body_hi) - radii[a]
                if d < best:
                    best = d
                    pb = a
        body[i] = best
        body_part[i] = pb
        best = math.inf
        pt = -1
        if edges.shape[0] > 0:
            for a in range(N_PARTS):
                d = segment_tunnel_nb(segs[i, a, 0], segs[i, a, 1], T_NR, edges, face) - radii[a]
                if d < best:
                    best = d
                    pt = a
        tun[i] = best
        tun_part[i] = pt


@njit(cache=True)
def _all_capsules_nb(
    qs: NDArray[np.float64], travels: NDArray[np.float64], geos: NDArray[np.float64],
    Ts: NDArray[np.float64], shapes: NDArray[np.float64], segs: NDArray[np.float64],
) -> None:  # fmt: skip
    R = np.empty((8, 3, 3))
    o = np.empty((8, 3))
    for i in range(qs.shape[0]):
        boom_capsules_nb(qs[i], travels[i], geos[i], Ts[i], shapes[i], R, o, segs[i])


@njit(cache=True)
def path_min_distance_nb(
    i: int, q_path: NDArray[np.float64], travel: float, qs: NDArray[np.float64],
    travels: NDArray[np.float64], geos: NDArray[np.float64], Ts: NDArray[np.float64],
    shapes: NDArray[np.float64], radii: NDArray[np.float64], body_lo: NDArray[np.float64],
    body_hi: NDArray[np.float64], body_parts: NDArray[np.bool_], T_NR: NDArray[np.float64],
    edges: NDArray[np.float64], tunnel_offset: float, out: NDArray[np.float64],
    face: NDArray[np.float64],
) -> None:  # fmt: skip
    """Boom i along q_path (k, 7), the others at qs: out = [min boom-boom-or-body distance,
    min tunnel distance minus tunnel_offset... per sample] as out (k, 2): column 0 the nearest
    other boom or the body, column 1 the tunnel."""
    n = qs.shape[0]
    segs = np.empty((n, N_PARTS, 2, 3))
    R = np.empty((8, 3, 3))
    o = np.empty((8, 3))
    for j in range(n):
        boom_capsules_nb(qs[j], travels[j], geos[j], Ts[j], shapes[j], R, o, segs[j])
    bb = np.empty((n, n))
    bbp = np.empty((n, n, 2), dtype=np.int64)
    body = np.empty(n)
    bp = np.empty(n, dtype=np.int64)
    tun = np.empty(n)
    tp = np.empty(n, dtype=np.int64)
    for k in range(q_path.shape[0]):
        boom_capsules_nb(q_path[k], travel, geos[i], Ts[i], shapes[i], R, o, segs[i])
        carrier_distances_nb(segs, radii, body_lo, body_hi, body_parts, T_NR, edges, bb, bbp,
                             body, bp, tun, tp, face)  # fmt: skip
        m = body[i]
        for j in range(n):
            if j != i and bb[i, j] < m:
                m = bb[i, j]
        out[k, 0] = m
        out[k, 1] = tun[i] - tunnel_offset


# ---------------------------------------------------------------- the model


@dataclass(frozen=True)
class FaceStep:
    """The excavated step at the face (m, tunnel frame): the face plane x_face; zone, how far
    behind the face the step has come in to the profile; toes (k, 3): (y, z, step) of the
    previous round's perimeter holes' toes, step = how far outside the profile each lies."""

    x_face: float
    zone: float
    toes: NDArray[np.float64]

    def __post_init__(self) -> None:
        t = np.asarray(self.toes, dtype=float)
        if not (math.isfinite(self.x_face) and math.isfinite(self.zone) and 0.0 < self.zone <= 20):
            raise ParameterError("face_step.zone", self.zone, "0 < zone <= 20 m")
        if t.ndim != 2 or t.shape[1] != 3 or t.shape[0] < 1 or not np.all(np.isfinite(t)):
            raise ParameterError("face_step.toes", t.shape, "(k >= 1, 3) finite (y, z, step)")
        if np.any(t[:, 2] < 0.0) or np.any(t[:, 2] > 1.0):
            raise ParameterError("face_step.toes", t[:, 2].tolist(), "steps 0 .. 1 m")


def face_array(edges: NDArray[np.float64], profile: TunnelProfile | None, fs: FaceStep
               ) -> NDArray[np.float64]:  # fmt: skip
    """[x_face, zone, step per edge] for the kernels: an edge's step is the smaller of the two
    toes nearest to its midpoint (the blasted perimeter taken to follow the toes)."""
    assert profile is not None
    pts = profile.outline(_OUTLINE_POINTS)
    mids = []
    for a, b in itertools.pairwise(pts):
        if float(np.hypot(*(b - a))) >= 1e-9:
            mids.append(0.5 * (a + b))
    m = np.array(mids)
    toes = np.asarray(fs.toes, dtype=float)
    d = np.hypot(m[:, None, 0] - toes[None, :, 0], m[:, None, 1] - toes[None, :, 1])
    near = np.argsort(d, axis=1)[:, : min(2, toes.shape[0])]
    steps = toes[near, 2].min(axis=1)
    return np.concatenate([[fs.x_face, fs.zone], steps])


def profile_edges(profile: TunnelProfile, n: int = _OUTLINE_POINTS) -> NDArray[np.float64]:
    """Edge lines (m, 3) of the profile's outline polygon: n_y y + n_z z + c >= 0 inside, unit
    normals (duplicate points dropped)."""
    pts = profile.outline(n)
    rows = []
    centre = np.array([0.0, 0.5 * profile.height])
    for a, b in itertools.pairwise(pts):
        d = b - a
        L = float(np.hypot(*d))
        if L < 1e-9:
            continue
        nrm = np.array([-d[1], d[0]]) / L
        c = -float(nrm @ a)
        if nrm @ centre + c < 0.0:  # inward normal
            nrm, c = -nrm, -c
        rows.append([nrm[0], nrm[1], c])
    return np.array(rows)


class CarrierGeometry:
    """The geometric model of a carrier (module docstring).

    carrier: the data set (jumboctl.rig.CarrierConfig); tunnel_profile: the plan's profile
    (None: no tunnel); rig_pose: the rig in the tunnel frame (jumboctl.boom.RigPose);
    tunnel_offset (m): the walls the booms work between lie this far outside the profile (the
    excavated section behind the face: for a round, the previous round's look-out, since its
    contour holes were drilled outward; 0: the profile itself); face_step: the excavated step
    at the face (`FaceStep`, module docstring; None: none)."""

    def __init__(
        self,
        carrier: CarrierConfig,
        tunnel_profile: TunnelProfile | None = None,
        rig_pose: RigPose | None = None,
        *,
        tunnel_offset: float = 0.0,
        face_step: FaceStep | None = None,
    ) -> None:
        if not (math.isfinite(tunnel_offset) and -1.0 < tunnel_offset <= 2.0):
            raise ParameterError("tunnel_offset", tunnel_offset, "-1 < offset <= 2 m")
        self.carrier = carrier
        self.n = carrier.n
        self.profile = tunnel_profile
        self.rig_pose = rig_pose if rig_pose is not None else RigPose()
        env = carrier.envelope
        self.radii = np.array(
            [env.boom_radius_m, env.cradle_radius_m, env.feed_radius_m, env.drill_radius_m]
        )
        self.booms = [carrier.boom_model(i) for i in range(self.n)]
        self.geos = np.stack([b.params.geo for b in self.booms]).astype(float)
        self.Ts = np.stack([carrier.base_T(i) for i in range(self.n)])
        self.shapes = np.array(
            [
                [b.spec.geometry.feed_length_m, b.spec.drill.com_behind_bit_m,
                 b.spec.drill.com_above_axis_m, env.drill_length_m,
                 min(float(b.params.geo[1]),
                     max(0.0, env.cradle_radius_m - env.feed_radius_m))]
                for b in self.booms
            ]
        )  # fmt: skip
        size = np.asarray(carrier.body.size_m, float)
        ctr = np.asarray(carrier.body.center_m, float)
        self.body_lo = ctr - 0.5 * size
        self.body_hi = ctr + 0.5 * size
        p = self.rig_pose
        self.T_NR = homogeneous(rotation_hpr(p.heading, p.pitch, p.roll), np.array([p.x, p.y, p.z]))
        self.edges = (
            profile_edges(tunnel_profile) if tunnel_profile is not None else np.zeros((0, 3))
        )
        self.edges[:, 2] += tunnel_offset  # every wall line moved outward: an exact offset
        self.face = np.zeros(2)
        if face_step is not None and self.edges.shape[0] > 0:
            self.face = face_array(self.edges, self.profile, face_step)
        n = self.n
        self._segs = np.empty((n, N_PARTS, 2, 3))
        self._bb = np.empty((n, n))
        self._bbp = np.empty((n, n, 2), dtype=np.int64)
        self._body = np.empty(n)
        self._bp = np.empty(n, dtype=np.int64)
        self._tun = np.empty(n)
        self._tp = np.empty(n, dtype=np.int64)
        self._q1 = np.empty((1, 7))
        self._out1 = np.empty((1, 2))

    # ---- reference path ------------------------------------------------------------------------
    def capsules(self, i: int, q: NDArray[np.float64], travel: float = 0.0) -> list[Capsule]:
        """Boom i's capsules in the rig frame R (numpy reference path, module docstring)."""
        boom = self.booms[i]
        T = frames(boom, np.asarray(q, float))
        fl, cb, ca, dl, lift = self.shapes[i]
        l_f = boom.params.geo[2]
        x7, z7, o7 = T[7, :3, 0], T[7, :3, 2], T[7, :3, 3]
        feed = l_f + float(q[6])
        c = o7 + (travel - cb) * x7 + ca * z7
        seg = [
            (T[2, :3, 3], T[3, :3, 3]),
            (T[3, :3, 3], o7 - feed * x7 + lift * z7),
            (o7, o7 - fl * x7),
            (c - 0.5 * dl * x7, c + 0.5 * dl * x7),
        ]
        B = self.Ts[i]
        out = []
        for k, (a, b) in enumerate(seg):
            out.append(
                Capsule(B[:3, :3] @ a + B[:3, 3], B[:3, :3] @ b + B[:3, 3], float(self.radii[k]),
                        PART_NAMES[k])
            )  # fmt: skip
        return out

    # ---- fast path -------------------------------------------------------------------------------
    def _check(self, qs: Sequence[NDArray[np.float64]], travels: Sequence[float] | None
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:  # fmt: skip
        qa = np.asarray(qs, dtype=float)
        if qa.shape != (self.n, 7) or not np.all(np.isfinite(qa)):
            raise ParameterError("qs", qa.shape, f"{self.n} finite joint vectors of 7")
        tr = np.zeros(self.n) if travels is None else np.asarray(travels, dtype=float)
        if tr.shape != (self.n,):
            raise ParameterError("travels", tr.shape, f"{self.n} drill travels (m)")
        return qa, tr

    def segments(self, qs: Sequence[NDArray[np.float64]],
                 travels: Sequence[float] | None = None) -> NDArray[np.float64]:  # fmt: skip
        """Capsule end points (N, N_PARTS, 2, 3) of every boom (compiled)."""
        qa, tr = self._check(qs, travels)
        _all_capsules_nb(qa, tr, self.geos, self.Ts, self.shapes, self._segs)
        return self._segs.copy()

    def distances(
        self, qs: Sequence[NDArray[np.float64]], travels: Sequence[float] | None = None
    ) -> Proximity:
        """Minimum distances of every boom at joints qs (N, 7) and drill travels (m)."""
        qa, tr = self._check(qs, travels)
        _all_capsules_nb(qa, tr, self.geos, self.Ts, self.shapes, self._segs)
        carrier_distances_nb(
            self._segs, self.radii, self.body_lo, self.body_hi, BODY_PARTS, self.T_NR, self.edges,
            self._bb, self._bbp, self._body, self._bp, self._tun, self._tp, self.face,
        )  # fmt: skip
        return self._proximity()

    def _proximity(self) -> Proximity:
        n = self.n
        bb = self._bb.tolist()  # small arrays: plain Python is faster than numpy reductions
        per = [min(row) for row in bb]
        pair = None
        m_bb = math.inf
        if n > 1:
            i = min(range(n), key=per.__getitem__)
            j = min(range(n), key=bb[i].__getitem__)
            m_bb = per[i]
            pair = (i, j, PART_NAMES[self._bbp[i, j, 0]], PART_NAMES[self._bbp[i, j, 1]])
        body = self._body.tolist()
        tun = self._tun.tolist()
        ib = min(range(n), key=body.__getitem__)
        it = min(range(n), key=tun.__getitem__)
        m_t = tun[it]
        return Proximity(
            boom_boom_m=m_bb, pair=pair,
            boom_tunnel_m=m_t,
            boom_tunnel_part=(it, PART_NAMES[self._tp[it]]) if math.isfinite(m_t) else None,
            boom_body_m=body[ib], body_part=(ib, PART_NAMES[self._bp[ib]]),
            per_boom_m=np.array(per), per_boom_body_m=np.array(body),
            per_boom_tunnel_m=np.array(tun),
        )  # fmt: skip

    def part_tunnel_distances(
        self, i: int, q: NDArray[np.float64], travel: float = 0.0
    ) -> NDArray[np.float64]:  # fmt: skip
        """Boom i at q (7,) with the drill at ``travel``: each part's distance to the tunnel wall
        (N_PARTS,) m, in PART_NAMES order (inf without a profile)."""
        out = np.full(N_PARTS, math.inf)
        if self.edges.shape[0] == 0:
            return out
        seg = np.empty((N_PARTS, 2, 3))
        boom_capsules_nb(np.asarray(q, dtype=float), float(travel), self.geos[i], self.Ts[i],
                         self.shapes[i], np.empty((8, 3, 3)), np.empty((8, 3)), seg)  # fmt: skip
        for k in range(N_PARTS):
            out[k] = segment_tunnel_nb(seg[k, 0], seg[k, 1], self.T_NR, self.edges,
                                       self.face) - self.radii[k]  # fmt: skip
        return out

    def boom_distances(
        self, i: int, q_i: NDArray[np.float64], qs: NDArray[np.float64],
        travels: NDArray[np.float64],
    ) -> tuple[float, float]:  # fmt: skip
        """Boom i at q_i, the others at qs (N, 7) with travels (N,), checked arrays (no copies):
        (distance to the nearest other boom or the body, distance to the tunnel) (m)."""
        out = self._out1
        self._q1[0] = q_i
        path_min_distance_nb(
            int(i), self._q1, float(travels[i]), qs, travels, self.geos, self.Ts, self.shapes,
            self.radii, self.body_lo, self.body_hi, BODY_PARTS, self.T_NR, self.edges, 0.0, out,
            self.face,
        )  # fmt: skip
        return float(out[0, 0]), float(out[0, 1])

    def path_distances(
        self, i: int, q_path: NDArray[np.float64], qs_others: Sequence[NDArray[np.float64]],
        travel: float = 0.0, travels: Sequence[float] | None = None,
    ) -> NDArray[np.float64]:  # fmt: skip
        """Boom i along q_path (k, 7), the others held at qs_others (N, 7; row i ignored):
        (k, 2) distances per sample: the nearest other boom or the body, and the tunnel."""
        qa, tr = self._check(qs_others, travels)
        qp = np.atleast_2d(np.asarray(q_path, dtype=float))
        if qp.ndim != 2 or qp.shape[1] != 7 or not np.all(np.isfinite(qp)):
            raise ParameterError("q_path", qp.shape, "(k, 7) finite joint vectors")
        out = np.empty((qp.shape[0], 2))
        path_min_distance_nb(
            int(i), qp, float(travel), qa, tr, self.geos, self.Ts, self.shapes, self.radii,
            self.body_lo, self.body_hi, BODY_PARTS, self.T_NR, self.edges, 0.0, out, self.face,
        )  # fmt: skip
        return out

    def path_clear(
        self, i: int, q_path: NDArray[np.float64], qs_others: Sequence[NDArray[np.float64]],
        stop_distance: float | None = None, *, tunnel_stop_distance: float | None = None,
        travel: float = 0.0, step: float = 0.005,
    ) -> tuple[bool, float]:  # fmt: skip
        """Is boom i's joint path q_path (k, 7) clear of the others (held at qs_others), the
        body and the tunnel? The path is densified to at most ``step`` (rad|m) per joint between
        samples. Returns (clear, the smallest boom-boom-or-body distance along it, m): clear
        when that stays >= stop_distance (default: the carrier's) and the tunnel distance >=
        tunnel_stop_distance (default: the carrier's), or, for a path that starts closer to
        the tunnel than that, >= its start's tunnel distance - 1 mm (a boom may always move
        away or along the wall, as the proximity supervision lets it)."""
        prox = self.carrier.proximity
        stop = prox.stop_distance_m if stop_distance is None else float(stop_distance)
        t_stop = (
            prox.tunnel_stop_distance_m if tunnel_stop_distance is None else tunnel_stop_distance
        )
        qp = densify(np.atleast_2d(np.asarray(q_path, dtype=float)), step)
        d = self.path_distances(i, qp, qs_others, travel)
        m = float(d[:, 0].min())
        ok = bool(m >= stop and d[:, 1].min() >= min(t_stop, float(d[0, 1]) - 1e-3))
        return ok, m


def densify(path: NDArray[np.float64], step: float) -> NDArray[np.float64]:
    """The path (k, n) with points inserted so that no joint moves more than step between
    neighbours (linear interpolation)."""
    if path.shape[0] < 2:
        return path
    out = [path[:1]]
    for a, b in itertools.pairwise(path):
        m = max(1, math.ceil(float(np.max(np.abs(b - a))) / step))
        s = np.linspace(0.0, 1.0, m + 1)[1:, None]
        out.append(a + s * (b - a))
    return np.vstack(out)
