"""Joint ↔ actuator mapping: cylinder lengths, moment arms, forces, for the whole boom.

Actuator coordinates s (7,), the quantities the joint controllers and draw-wire sensors use:
    s = [L_rear_left, L_rear_right, L_extension, θ_motor, L_tilt, L_swing, L_feed_extension]
pin-to-pin cylinder lengths in m, θ_motor in rad.

Equations:
- Cylinder across a revolute joint (law of cosines, jumbo_domain.md §4.5), pivots at a and b
  from the joint axis, included angle φ0+θ:  L(θ) = √(a² + b² − 2ab·cos(φ0+θ)),
  θ(L) = arccos((a² + b² − L²)/(2ab)) − φ0,  moment arm dL/dθ = ab·sin(φ0+θ)/L.
  Used for feed tilt q5 and feed swing q6.
- Rear arm (q1 swing, q2 lift about the same pivot, a universal joint): two cylinders from
  carrier points A_l = (x_A, +y_A, z_A), A_r = (x_A, −y_A, z_A) (base frame) to boom points
  B_l = (x_B, +y_B, z_B), B_r = (x_B, −y_B, z_B) (frame 2, fixed to the boom base section):
  L_l,r(q1, q2) = |Rz(q1)·Ry(−q2)·B_l,r − A_l,r|. With both pivots below the boom, extending both
  lifts the boom; extending the left and retracting the right swings it to the right (−q1)
  (left/right = +y/−y). dL/dq = (z_j × (R·B))·(R·B − A)/L with z_1 = z_B, z_2 = −y of frame 1.
  The inverse (L_l, L_r) → (q1, q2) is Newton's method on this 2×2 map.
- Prismatic joints: L = L_retracted + q (q3 extension, q7 compensation). Motor: θ_m = n·q4.
- Forces: the generalized joint forces τ (N·m or N) and the actuator forces F (N, N·m for the
  motor) satisfy τ = (∂s/∂q)ᵀ·F (virtual work), so F = (∂s/∂q)⁻ᵀ·τ; F > 0 pushes (extends).

Reference functions take a `Boom`; the `_nb` kernels take the plain array from
`cylinder_params(boom)` and are callable from other @njit code.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from jumboctl.boom._model import Boom
from jumboctl.errors import ParameterError

# cylinder_params layout
_A5, _B5, _P5, _A6, _B6, _P6, _L3, _L7, _GEAR = range(9)
_AX, _AY, _AZ, _BX, _BY, _BZ = range(9, 15)
ACTUATOR_NAMES: tuple[str, ...] = (
    "rear_left",
    "rear_right",
    "extension",
    "rotation_motor",
    "tilt",
    "swing",
    "feed_extension",
)


def cylinder_params(boom: Boom) -> np.ndarray:
    """Plain array of the actuator geometry (SI) for the compiled kernels, shape (15,)."""
    c = boom.spec.cylinders
    return np.array(
        [
            c.tilt.a_m,
            c.tilt.b_m,
            math.radians(c.tilt.phi0_deg),
            c.swing.a_m,
            c.swing.b_m,
            math.radians(c.swing.phi0_deg),
            c.extension.retracted_m,
            c.feed_extension.retracted_m,
            c.rotation.gear_ratio,
            *c.rear.carrier_point_m,
            *c.rear.boom_point_m,
        ]
    )


# ---------------------------------------------------------------- single cylinder


@njit(cache=True)
def cosine_length(theta: float, a: float, b: float, phi0: float) -> float:
    """Cylinder length L (m) at joint angle theta (rad): √(a²+b²−2ab·cos(φ0+θ))."""
    return math.sqrt(a * a + b * b - 2.0 * a * b * math.cos(phi0 + theta))


@njit(cache=True)
def cosine_angle(length: float, a: float, b: float, phi0: float) -> float:
    """Joint angle θ (rad) at cylinder length L (m): arccos((a²+b²−L²)/(2ab)) − φ0."""
    c = (a * a + b * b - length * length) / (2.0 * a * b)
    c = max(-1.0, min(1.0, c))
    return math.acos(c) - phi0


@njit(cache=True)
def cosine_arm(theta: float, a: float, b: float, phi0: float) -> float:
    """Moment arm dL/dθ (m/rad) = ab·sin(φ0+θ)/L."""
    return a * b * math.sin(phi0 + theta) / cosine_length(theta, a, b, phi0)


# ---------------------------------------------------------------- rear arm (two cylinders)


@njit(cache=True, inline="always")
def _rear_side(
    c1: float, s1: float, tx: float, tz: float, sg: float, cyl: np.ndarray
) -> tuple[float, float, float]:
    """One rear cylinder (sg = +1 left, −1 right): its length and ∂L/∂q1, ∂L/∂q2."""
    by = sg * cyl[_BY]
    px = c1 * tx - s1 * by
    py = s1 * tx + c1 * by
    pz = tz
    dx = px - cyl[_AX]
    dy = py - sg * cyl[_AY]
    dz = pz - cyl[_AZ]
    L = math.sqrt(dx * dx + dy * dy + dz * dz)
    # joint 1 axis z: z × p = (−py, px, 0)
    j1 = (-py * dx + px * dy) / L
    # joint 2 axis w = −y of frame 1 = (s1, −c1, 0): w × p = (−c1·pz, −s1·pz, s1·py + c1·px)
    j2 = (-c1 * pz * dx - s1 * pz * dy + (s1 * py + c1 * px) * dz) / L
    return L, j1, j2


@njit(cache=True, inline="always")
def rear_lengths_s(q1: float, q2: float, cyl: np.ndarray) -> tuple[float, ...]:
    """`rear_lengths` as scalars, no array: (L_left, L_right, J00, J01, J10, J11) with
    J = ∂L/∂(q1, q2) row by row (compiled)."""
    c1 = math.cos(q1)
    s1 = math.sin(q1)
    c2 = math.cos(q2)
    s2 = math.sin(q2)
    bx = cyl[_BX]
    bz = cyl[_BZ]
    # R = Rz(q1)·Ry(−q2); Ry(−q2)·B = (c2·bx − s2·bz, by, s2·bx + c2·bz); B_r = B_l mirrored in y
    tx = c2 * bx - s2 * bz
    tz = s2 * bx + c2 * bz
    ll, j00, j01 = _rear_side(c1, s1, tx, tz, 1.0, cyl)
    lr, j10, j11 = _rear_side(c1, s1, tx, tz, -1.0, cyl)
    return ll, lr, j00, j01, j10, j11


@njit(cache=True)
def rear_lengths(q1: float, q2: float, cyl: np.ndarray) -> tuple[float, float, np.ndarray]:
    """Rear-arm cylinder lengths (L_left, L_right) m and their Jacobian ∂L/∂(q1, q2) (2, 2)."""
    ll, lr, j00, j01, j10, j11 = rear_lengths_s(q1, q2, cyl)
    jac = np.empty((2, 2))
    jac[0, 0] = j00
    jac[0, 1] = j01
    jac[1, 0] = j10
    jac[1, 1] = j11
    return ll, lr, jac


@njit(cache=True)
def rear_angles(
    length_left: float, length_right: float, cyl: np.ndarray, q1_guess: float, q2_guess: float
) -> tuple[float, float, float]:
    """Invert the rear arm: (q1, q2) rad from (L_left, L_right) m by Newton; returns residual m."""
    q1 = q1_guess
    q2 = q2_guess
    res = 1e300
    for _ in range(60):
        Ll, Lr, j00, j01, j10, j11 = rear_lengths_s(q1, q2, cyl)
        fl = Ll - length_left
        fr = Lr - length_right
        res = max(abs(fl), abs(fr))
        if res < 1e-13:
            break
        det = j00 * j11 - j01 * j10
        d1 = (j11 * fl - j01 * fr) / det
        d2 = (-j10 * fl + j00 * fr) / det
        # limit the step to keep Newton inside the basin
        m = max(abs(d1), abs(d2))
        if m > 0.3:
            d1 *= 0.3 / m
            d2 *= 0.3 / m
        q1 -= d1
        q2 -= d2
    return q1, q2, res


# ---------------------------------------------------------------- whole boom (compiled)


@njit(cache=True)
def joints_to_actuators_nb(q: np.ndarray, cyl: np.ndarray) -> np.ndarray:
    """Actuator coordinates s (7,) from joints q (7,) (compiled)."""
    s = np.empty(7)
    Ll, Lr, _ = rear_lengths(q[0], q[1], cyl)
    s[0] = Ll
    s[1] = Lr
    s[2] = cyl[_L3] + q[2]
    s[3] = cyl[_GEAR] * q[3]
    s[4] = cosine_length(q[4], cyl[_A5], cyl[_B5], cyl[_P5])
    s[5] = cosine_length(q[5], cyl[_A6], cyl[_B6], cyl[_P6])
    s[6] = cyl[_L7] + q[6]
    return s


@njit(cache=True, inline="always")
def actuators_to_joints_into(
    s0: float, s1: float, s2: float, s3: float, s4: float, s5: float, s6: float,
    cyl: np.ndarray, q: np.ndarray,
) -> None:  # fmt: skip
    """Joints into q (7,) from the actuator coordinates s0..s6; q[0], q[1] on entry seed the
    rear-arm Newton. No allocation (the plant calls it every fast cycle)."""
    q1, q2, _ = rear_angles(s0, s1, cyl, q[0], q[1])
    q[0] = q1
    q[1] = q2
    q[2] = s2 - cyl[_L3]
    q[3] = s3 / cyl[_GEAR]
    q[4] = cosine_angle(s4, cyl[_A5], cyl[_B5], cyl[_P5])
    q[5] = cosine_angle(s5, cyl[_A6], cyl[_B6], cyl[_P6])
    q[6] = s6 - cyl[_L7]


@njit(cache=True)
def actuators_to_joints_nb(s: np.ndarray, cyl: np.ndarray, q_guess: np.ndarray) -> np.ndarray:
    """Joints q (7,) from actuator coordinates s (7,); q_guess seeds the rear-arm Newton."""
    q = np.empty(7)
    q[0] = q_guess[0]
    q[1] = q_guess[1]
    actuators_to_joints_into(s[0], s[1], s[2], s[3], s[4], s[5], s[6], cyl, q)
    return q


@njit(cache=True)
def actuator_jacobian_nb(q: np.ndarray, cyl: np.ndarray) -> np.ndarray:
    """∂s/∂q (7, 7): block diagonal except the coupled rear-arm 2×2 block (compiled)."""
    Js = np.zeros((7, 7))
    _, _, jac = rear_lengths(q[0], q[1], cyl)
    Js[0, 0] = jac[0, 0]
    Js[0, 1] = jac[0, 1]
    Js[1, 0] = jac[1, 0]
    Js[1, 1] = jac[1, 1]
    Js[2, 2] = 1.0
    Js[3, 3] = cyl[_GEAR]
    Js[4, 4] = cosine_arm(q[4], cyl[_A5], cyl[_B5], cyl[_P5])
    Js[5, 5] = cosine_arm(q[5], cyl[_A6], cyl[_B6], cyl[_P6])
    Js[6, 6] = 1.0
    return Js


@njit(cache=True)
def actuator_forces_nb(q: np.ndarray, tau: np.ndarray, cyl: np.ndarray) -> np.ndarray:
    """Actuator forces F (N; N·m for the motor) that produce joint forces tau: (∂s/∂q)ᵀF = τ."""
    Js = actuator_jacobian_nb(q, cyl)
    F = np.empty(7)
    # rear 2×2 block: [J00 J10; J01 J11]·[F0; F1] = [τ0; τ1]
    a = Js[0, 0]
    b = Js[1, 0]
    c = Js[0, 1]
    d = Js[1, 1]
    det = a * d - b * c
    F[0] = (d * tau[0] - b * tau[1]) / det
    F[1] = (-c * tau[0] + a * tau[1]) / det
    for i in range(2, 7):
        F[i] = tau[i] / Js[i, i]
    return F


# ---------------------------------------------------------------- public reference API


def rear_lengths_reference(boom: Boom, q1: float, q2: float) -> np.ndarray:
    """Reference rear-arm lengths (m), plain vectors: L = |Rz(q1)·Ry(−q2)·B − A|."""
    r = boom.spec.cylinders.rear
    c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
    Rz = np.array([[c1, -s1, 0.0], [s1, c1, 0.0], [0.0, 0.0, 1.0]])
    Ry = np.array([[c2, 0.0, -s2], [0.0, 1.0, 0.0], [s2, 0.0, c2]])  # Ry(−q2)
    mirror = np.array([1.0, -1.0, 1.0])
    A_l = np.array(r.carrier_point_m)
    B_l = np.array(r.boom_point_m)
    L_l = np.linalg.norm(Rz @ Ry @ B_l - A_l)
    L_r = np.linalg.norm(Rz @ Ry @ (B_l * mirror) - A_l * mirror)
    return np.array([L_l, L_r])


def _vec7(key: str, v: object, allowed: str) -> np.ndarray:
    """``v`` as a finite float64 array of shape (7,); ParameterError naming ``key`` otherwise."""
    try:
        arr = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(key, v, allowed) from None
    if arr.shape != (7,) or not np.all(np.isfinite(arr)):
        raise ParameterError(key, np.ravel(arr).tolist(), allowed)
    return arr


def joints_to_actuators(boom: Boom, q: object) -> np.ndarray:
    """Actuator coordinates s (7,) (m, rad for the motor) from joints q (rad/m)."""
    qa = boom.check_q(q)
    return joints_to_actuators_nb(qa, cylinder_params(boom))


def actuators_to_joints(boom: Boom, s: object, q_guess: object | None = None) -> np.ndarray:
    """Joints q (7,) from actuator coordinates s; ParameterError if s maps outside the ranges."""
    sa = _vec7("s", s, "7 finite actuator coordinates (m, rad for the motor)")
    cyl = cylinder_params(boom)
    guess = boom.pref if q_guess is None else _vec7("q_guess", q_guess, "7 finite joint values")
    q = actuators_to_joints_nb(sa, cyl, guess)
    _, _, res = rear_angles(sa[0], sa[1], cyl, guess[0], guess[1])
    if res > 1e-9:
        raise ParameterError(
            "s[0:2] (rear cylinders)", list(sa[:2]), "lengths the rear arm can take"
        )
    for i, (L, k) in enumerate(((sa[4], "tilt"), (sa[5], "swing")), start=4):
        spec = getattr(boom.spec.cylinders, k)
        lmin = abs(spec.a_m - spec.b_m)
        lmax = spec.a_m + spec.b_m
        if not lmin < L < lmax:
            raise ParameterError(f"s[{i}] ({k} cylinder)", float(L), f"{lmin:g} < L < {lmax:g} m")
    return boom.check_q(q, source="q from actuators")


def actuator_jacobian(boom: Boom, q: object) -> np.ndarray:
    """∂s/∂q (7, 7): moment arms (m/rad), 1 for prismatic joints, gear ratio for the motor."""
    qa = _vec7("q", q, "7 finite joint values (rad or m)")
    return actuator_jacobian_nb(qa, cylinder_params(boom))


def actuator_forces(boom: Boom, q: object, tau: object) -> np.ndarray:
    """Actuator forces F (N; N·m for the motor) that produce joint torques/forces tau."""
    qa = _vec7("q", q, "7 finite joint values (rad or m)")
    ta = _vec7("tau", tau, "7 finite joint torques / forces (N·m or N)")
    return actuator_forces_nb(qa, ta, cylinder_params(boom))


def actuator_ranges(boom: Boom, n: int = 61) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) of each actuator coordinate over the joint ranges (rear arm sampled on n×n)."""
    cyl = cylinder_params(boom)
    lo, hi = boom.lo, boom.hi
    s_lo = joints_to_actuators_nb(lo.copy(), cyl)
    s_hi = joints_to_actuators_nb(hi.copy(), cyl)
    smin = np.minimum(s_lo, s_hi)
    smax = np.maximum(s_lo, s_hi)
    rl = []
    for a in np.linspace(lo[0], hi[0], n):
        for b in np.linspace(lo[1], hi[1], n):
            Ll, Lr, _ = rear_lengths(a, b, cyl)
            rl.append((Ll, Lr))
    r = np.array(rl)
    smin[:2] = r.min(axis=0)
    smax[:2] = r.max(axis=0)
    return smin, smax
