"""Inverse kinematics to a blasthole (collar point + direction), and parallel holding.

Method (jumbo_domain.md §4.3):
1. Analytic first guess for a chosen feed roll q4 and feed extension q7: wrist point
   W = p − v, v the wrist→collar vector (first v = (l_f+q7)·u, then refined from FK),
   q1 = atan2(W_y, W_x), q2 = atan2(W_z, √(W_x²+W_y²)), q3 = |W| − L_b; the feed direction in
   the roll frame w = Rx(q4)ᵀ·R_b(q1,q2)ᵀ·u = (c5·c6, s6, s5·c6) gives q6 = asin(w_y),
   q5 = atan2(w_z, w_x).
2. Damped least squares (Wampler 1986; Buss 2004 eq. 11) on the 5-DOF task
   e = [p* − p; n1·r; n2·r] (r = rotation vector taking u to u*, n1, n2 ⟂ u; roll about the hole
   axis is free): Δq = Jᵀ(JJᵀ + λ²I)⁻¹e + (I − J#J)·k(q_pref − q) (null-space term toward the
   preferred configuration, Liégeois 1977), with an active set for joint limits (a joint that
   would cross its limit is locked there and its column removed, then the step is re-solved).
   The damping shrinks with the task error, λ_eff = λ·min(1, max(|e|/0.05, 1e-3)), so the last
   iterations are Gauss–Newton; a step that increases the error is rejected and λ raised
   (Levenberg–Marquardt safeguard, in `dls_nb`). Task steps are clipped to 0.25 m / 0.25 rad.
   The analytic guess already solves most holes exactly when it lands inside the limits; it
   resolves the 2-DOF redundancy to roll q4 = 0 and the preferred feed extension.
3. Several seeds (warm start, then analytic guesses for q4 ∈ {0, π, ±π/2}, q7 ∈ {pref, min,
   max}); the first that meets the tolerances wins. If none does, `UnreachableError` says why.

`dls_step` is the readable numpy reference of one iteration; `dls_step_nb` is the compiled
kernel used by `ik_nb` (plain arrays only, callable from other @njit code). Tests hold them equal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from jumboctl.boom._kinematics import frames, frames_into, jacobian, jacobian_from_frames
from jumboctl.boom._model import JOINT_NAMES, REVOLUTE, Boom
from jumboctl.errors import ParameterError

MAX_STEP_POSITION = 0.25  # m, task-space step clip per iteration
MAX_STEP_ANGLE = 0.25  # rad
DAMPING_SCALE = 0.05  # task error (m or rad) below which the damping shrinks in proportion
STATUS_OK = 0
STATUS_NOT_CONVERGED = 1


class UnreachableError(ValueError):
    """A hole the boom cannot reach; says by how much and which joints sit at their limits."""

    def __init__(
        self,
        collar: np.ndarray,
        direction: np.ndarray,
        position_error: float,
        angle_error: float,
        joints_at_limits: list[str],
        q_best: np.ndarray | None,
        reason: str = "",
    ):
        self.collar = np.asarray(collar, dtype=float)
        self.direction = np.asarray(direction, dtype=float)
        self.position_error = float(position_error)
        self.angle_error = float(angle_error)
        self.joints_at_limits = list(joints_at_limits)
        self.q_best = None if q_best is None else np.asarray(q_best, dtype=float)
        c = ", ".join(f"{v:.3f}" for v in self.collar)
        d = ", ".join(f"{v:.4f}" for v in self.direction)
        limits = ", ".join(self.joints_at_limits) if self.joints_at_limits else "none"
        msg = (
            f"hole unreachable: collar ({c}) m, direction ({d}); best attempt misses the collar by "
            f"{self.position_error * 1000:.1f} mm and the direction by "
            f"{math.degrees(self.angle_error):.2f} deg; joints at their limits: {limits}"
        )
        if reason:
            msg += f"; {reason}"
        self.reason = msg
        super().__init__(msg)


@dataclass(frozen=True)
class IKResult:
    """An IK solution: q (7,) rad/m, residuals (m, rad), DLS iterations, seeds tried."""

    q: np.ndarray
    position_error: float
    angle_error: float
    iterations: int
    seeds: int


# ---------------------------------------------------------------- reference (numpy) path


def task_basis(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors n1, n2 orthogonal to unit u (and to each other)."""
    k = int(np.argmin(np.abs(u)))
    a = np.zeros(3)
    a[k] = 1.0
    n1 = np.cross(u, a)
    n1 = n1 / np.linalg.norm(n1)
    n2 = np.cross(u, n1)
    return n1, n2


def rotation_vector(u: np.ndarray, u_des: np.ndarray) -> np.ndarray:
    """Rotation vector r (rad) that turns unit u into unit u_des: axis u×u*, angle ∠(u, u*)."""
    c = np.cross(u, u_des)
    s = np.linalg.norm(c)
    angle = math.atan2(s, float(u @ u_des))
    if s < 1e-12:
        if angle < 1e-6:
            return np.zeros(3)
        return angle * task_basis(u)[0]
    return c * (angle / s)


def dls_step(
    boom: Boom,
    q: np.ndarray,
    p_des: np.ndarray,
    u_des: np.ndarray,
    pref: np.ndarray,
    lam: float,
    k_null: float,
) -> np.ndarray:
    """One DLS iteration (reference): returns the new q (clamped to the joint limits)."""
    lo, hi = boom.lo, boom.hi
    T = frames(boom, q)
    p = T[7, :3, 3]
    u = T[7, :3, 0]
    J6 = jacobian(boom, q)
    e_p = p_des - p
    n_p = np.linalg.norm(e_p)
    if n_p > MAX_STEP_POSITION:
        e_p = e_p * (MAX_STEP_POSITION / n_p)
    r = rotation_vector(u, u_des)
    n_r = np.linalg.norm(r)
    if n_r > MAX_STEP_ANGLE:
        r = r * (MAX_STEP_ANGLE / n_r)
    n1, n2 = task_basis(u)
    J = np.vstack([J6[:3], n1 @ J6[3:], n2 @ J6[3:]])
    e = np.concatenate([e_p, [n1 @ r, n2 @ r]])
    lam = lam * min(1.0, max(float(np.linalg.norm(e)) / DAMPING_SCALE, 1e-3))
    locked = np.zeros(7, dtype=bool)
    dq = np.zeros(7)
    for _ in range(8):
        Jf = np.where(locked, 0.0, J)
        ef = e - J[:, locked] @ dq[locked]
        A = Jf @ Jf.T + lam**2 * np.eye(5)
        dq_task = Jf.T @ np.linalg.solve(A, ef)
        z = np.where(locked, 0.0, k_null * (pref - q))
        dq_null = z - Jf.T @ np.linalg.solve(A, Jf @ z)
        dq_free = dq_task + dq_null
        newly = ~locked & ((q + dq_free > hi) | (q + dq_free < lo))
        dq = np.where(locked, dq, dq_free)
        if not newly.any():
            break
        dq = np.where(newly & (q + dq_free > hi), hi - q, dq)
        dq = np.where(newly & (q + dq_free < lo), lo - q, dq)
        locked = locked | newly
    return np.clip(q + dq, lo, hi)


# ---------------------------------------------------------------- compiled (numba) path


@njit(cache=True)
def _solve5(A: np.ndarray, b: np.ndarray, x: np.ndarray) -> None:
    """Solve the SPD 5×5 system A x = b by Cholesky (A is overwritten by its factor)."""
    n = 5
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        d = math.sqrt(s)
        A[j, j] = d
        for i in range(j + 1, n):
            t = A[i, j]
            for k in range(j):
                t -= A[i, k] * A[j, k]
            A[i, j] = t / d
    for i in range(n):
        t = b[i]
        for k in range(i):
            t -= A[i, k] * x[k]
        x[i] = t / A[i, i]
    for i in range(n - 1, -1, -1):
        t = x[i]
        for k in range(i + 1, n):
            t -= A[k, i] * x[k]
        x[i] = t / A[i, i]


@njit(cache=True)
def _errors(
    p_des: np.ndarray, u_des: np.ndarray, R: np.ndarray, o: np.ndarray
) -> tuple[float, float]:
    """(|p* − p| m, ∠(u, u*) rad) for frames R, o."""
    ex = p_des[0] - o[7, 0]
    ey = p_des[1] - o[7, 1]
    ez = p_des[2] - o[7, 2]
    ux = R[7, 0, 0]
    uy = R[7, 1, 0]
    uz = R[7, 2, 0]
    cx = uy * u_des[2] - uz * u_des[1]
    cy = uz * u_des[0] - ux * u_des[2]
    cz = ux * u_des[1] - uy * u_des[0]
    s = math.sqrt(cx * cx + cy * cy + cz * cz)
    c = ux * u_des[0] + uy * u_des[1] + uz * u_des[2]
    return math.sqrt(ex * ex + ey * ey + ez * ez), math.atan2(s, c)


@njit(cache=True)
def dls_step_nb(
    q: np.ndarray,
    p_des: np.ndarray,
    u_des: np.ndarray,
    geo: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    pref: np.ndarray,
    lam: float,
    k_null: float,
    q_out: np.ndarray,
) -> None:
    """One compiled DLS iteration from q into q_out (same algorithm as `dls_step`)."""
    R = np.empty((8, 3, 3))
    o = np.empty((8, 3))
    frames_into(q, geo, R, o)
    J6 = np.empty((6, 7))
    jacobian_from_frames(R, o, o[7], J6)
    u = R[7, :, 0].copy()
    e = np.empty(5)
    for r in range(3):
        e[r] = p_des[r] - o[7, r]
    n_p = math.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2)
    if n_p > MAX_STEP_POSITION:
        for r in range(3):
            e[r] *= MAX_STEP_POSITION / n_p
    # rotation vector u -> u_des
    cx = u[1] * u_des[2] - u[2] * u_des[1]
    cy = u[2] * u_des[0] - u[0] * u_des[2]
    cz = u[0] * u_des[1] - u[1] * u_des[0]
    s = math.sqrt(cx * cx + cy * cy + cz * cz)
    ang = math.atan2(s, u[0] * u_des[0] + u[1] * u_des[1] + u[2] * u_des[2])
    # basis orthogonal to u
    k = 0
    if abs(u[1]) < abs(u[k]):
        k = 1
    if abs(u[2]) < abs(u[k]):
        k = 2
    a = np.zeros(3)
    a[k] = 1.0
    n1 = np.array([u[1] * a[2] - u[2] * a[1], u[2] * a[0] - u[0] * a[2], u[0] * a[1] - u[1] * a[0]])
    nn = math.sqrt(n1[0] ** 2 + n1[1] ** 2 + n1[2] ** 2)
    n1 /= nn
    n2 = np.array(
        [u[1] * n1[2] - u[2] * n1[1], u[2] * n1[0] - u[0] * n1[2], u[0] * n1[1] - u[1] * n1[0]]
    )
    rv = np.zeros(3)
    if s >= 1e-12:
        rv[0] = cx * ang / s
        rv[1] = cy * ang / s
        rv[2] = cz * ang / s
    elif ang >= 1e-6:
        rv[:] = ang * n1
    n_r = math.sqrt(rv[0] ** 2 + rv[1] ** 2 + rv[2] ** 2)
    if n_r > MAX_STEP_ANGLE:
        rv *= MAX_STEP_ANGLE / n_r
    e[3] = n1[0] * rv[0] + n1[1] * rv[1] + n1[2] * rv[2]
    e[4] = n2[0] * rv[0] + n2[1] * rv[1] + n2[2] * rv[2]
    J = np.empty((5, 7))
    for i in range(7):
        J[0, i] = J6[0, i]
        J[1, i] = J6[1, i]
        J[2, i] = J6[2, i]
        J[3, i] = n1[0] * J6[3, i] + n1[1] * J6[4, i] + n1[2] * J6[5, i]
        J[4, i] = n2[0] * J6[3, i] + n2[1] * J6[4, i] + n2[2] * J6[5, i]
    locked = np.zeros(7, dtype=np.bool_)
    dq = np.zeros(7)
    Jf = np.empty((5, 7))
    ef = np.empty(5)
    A = np.empty((5, 5))
    y = np.empty(5)
    z = np.empty(7)
    Jz = np.empty(5)
    y2 = np.empty(5)
    dq_free = np.empty(7)
    ne = math.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2 + e[3] ** 2 + e[4] ** 2)
    lam_eff = lam * min(1.0, max(ne / DAMPING_SCALE, 1e-3))
    lam2 = lam_eff * lam_eff
    for _ in range(8):
        for r in range(5):
            acc = e[r]
            for i in range(7):
                if locked[i]:
                    Jf[r, i] = 0.0
                    acc -= J[r, i] * dq[i]
                else:
                    Jf[r, i] = J[r, i]
            ef[r] = acc
        for r in range(5):
            for c in range(5):
                acc = lam2 if r == c else 0.0
                for i in range(7):
                    acc += Jf[r, i] * Jf[c, i]
                A[r, c] = acc
        A2 = A.copy()
        _solve5(A, ef, y)
        for i in range(7):
            z[i] = 0.0 if locked[i] else k_null * (pref[i] - q[i])
        for r in range(5):
            acc = 0.0
            for i in range(7):
                acc += Jf[r, i] * z[i]
            Jz[r] = acc
        _solve5(A2, Jz, y2)
        any_new = False
        for i in range(7):
            acc = z[i]
            for r in range(5):
                acc += Jf[r, i] * (y[r] - y2[r])
            dq_free[i] = acc
        for i in range(7):
            if not locked[i]:
                dq[i] = dq_free[i]
        for i in range(7):
            if not locked[i]:
                if q[i] + dq_free[i] > hi[i]:
                    dq[i] = hi[i] - q[i]
                    locked[i] = True
                    any_new = True
                elif q[i] + dq_free[i] < lo[i]:
                    dq[i] = lo[i] - q[i]
                    locked[i] = True
                    any_new = True
        if not any_new:
            break
    for i in range(7):
        v = q[i] + dq[i]
        if v > hi[i]:
            v = hi[i]
        elif v < lo[i]:
            v = lo[i]
        q_out[i] = v


@njit(cache=True)
def dls_nb(
    p_des: np.ndarray,
    u_des: np.ndarray,
    q0: np.ndarray,
    geo: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    pref: np.ndarray,
    lam: float,
    k_null: float,
    max_iter: int,
    tol_p: float,
    tol_a: float,
) -> tuple[np.ndarray, float, float, int]:
    """Iterate DLS from q0: (q, position error m, angle error rad, iterations).

    Levenberg–Marquardt safeguard: a step that increases ep + ea is rejected and the damping
    multiplied by 4 (reset toward 1 after an accepted step); stops when the damping exceeds 1e6.
    """
    q = q0.copy()
    qn = np.empty(7)
    R = np.empty((8, 3, 3))
    o = np.empty((8, 3))
    it = 0
    mu = 1.0
    frames_into(q, geo, R, o)
    ep, ea = _errors(p_des, u_des, R, o)
    while it < max_iter and (ep > tol_p or ea > tol_a):
        dls_step_nb(q, p_des, u_des, geo, lo, hi, pref, lam * mu, k_null, qn)
        it += 1
        frames_into(qn, geo, R, o)
        ep_n, ea_n = _errors(p_des, u_des, R, o)
        if ep_n + ea_n <= ep + ea:
            q[:] = qn
            ep = ep_n
            ea = ea_n
            mu = max(1.0, 0.25 * mu)
        else:
            mu *= 4.0
            if mu > 1e6:
                break
    return q, ep, ea, it


@njit(cache=True)
def analytic_seed_nb(
    p_des: np.ndarray,
    u_des: np.ndarray,
    q4: float,
    q7: float,
    geo: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
) -> np.ndarray:
    """Analytic first guess for feed roll q4 and feed extension q7 (clamped to limits)."""
    q = np.zeros(7)
    q[3] = q4
    q[6] = q7
    W = p_des - (geo[2] + q7) * u_des
    R = np.empty((8, 3, 3))
    o = np.empty((8, 3))
    for _ in range(4):
        q[0] = math.atan2(W[1], W[0])
        q[1] = math.atan2(W[2], math.hypot(W[0], W[1]))
        q[2] = math.sqrt(W[0] ** 2 + W[1] ** 2 + W[2] ** 2) - geo[0]
        q[4], q[5] = parallel_wrist_nb(q, u_des)
        for i in range(7):
            q[i] = min(hi[i], max(lo[i], q[i]))
        frames_into(q, geo, R, o)
        for r in range(3):
            W[r] = p_des[r] - (o[7, r] - o[3, r])
    return q


@njit(cache=True)
def ik_nb(
    p_des: np.ndarray,
    u_des: np.ndarray,
    q_warm: np.ndarray,
    use_warm: bool,
    geo: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    pref: np.ndarray,
    lam: float,
    k_null: float,
    max_iter: int,
    tol_p: float,
    tol_a: float,
    max_seeds: int,
) -> tuple[np.ndarray, float, float, int, int, int]:
    """Multi-seed DLS IK: (q_best, pos err m, angle err rad, iterations, seeds tried, status)."""
    best_q = np.zeros(7)
    best_cost = 1e300
    best_ep = 1e300
    best_ea = 1e300
    total = 0
    n_seed = 0
    q4s = np.array([0.0, math.pi, 0.5 * math.pi, -0.5 * math.pi])
    q7s = np.array([pref[6], lo[6], hi[6]])
    n_cand = 1 + q4s.size * q7s.size
    for c in range(n_cand):
        if n_seed >= max_seeds:
            break
        if c == 0:
            if not use_warm:
                continue
            q0 = q_warm.copy()
            for i in range(7):
                q0[i] = min(hi[i], max(lo[i], q0[i]))
        else:
            j = c - 1
            q4 = min(hi[3], max(lo[3], q4s[j % q4s.size]))
            q0 = analytic_seed_nb(p_des, u_des, q4, q7s[j // q4s.size], geo, lo, hi)
        n_seed += 1
        q, ep, ea, it = dls_nb(
            p_des, u_des, q0, geo, lo, hi, pref, lam, k_null, max_iter, tol_p, tol_a
        )
        total += it
        if (ep > tol_p or ea > tol_a) and k_null != 0.0:
            # polish without the null-space term (it can chatter against joint limits)
            q, ep, ea, it = dls_nb(
                p_des, u_des, q, geo, lo, hi, pref, lam, 0.0, max_iter, tol_p, tol_a
            )
            total += it
        cost = ep + ea
        if cost < best_cost:
            best_cost = cost
            best_q[:] = q
            best_ep = ep
            best_ea = ea
        if ep <= tol_p and ea <= tol_a:
            return best_q, best_ep, best_ea, total, n_seed, STATUS_OK
    return best_q, best_ep, best_ea, total, n_seed, STATUS_NOT_CONVERGED


# ---------------------------------------------------------------- public API


def _point(v: object, key: str, allowed: str = "3 finite numbers (m)") -> np.ndarray:
    """v as a float (3,) array; ParameterError(key) unless it is 3 finite numbers."""
    a = np.asarray(v, dtype=float).ravel()
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ParameterError(key, v, allowed)
    return a


def _unit(v: object, key: str) -> np.ndarray:
    """v normalised to unit length; ParameterError(key) for a non-finite or zero vector.

    The vector is divided by its largest |component| before the norm is taken, so any finite
    length (1e-300 .. 1e308) normalises without underflow or overflow.
    """
    a = _point(v, key, "3 finite numbers")
    big = float(np.max(np.abs(a)))
    if big == 0.0:
        raise ParameterError(key, a.tolist(), "a non-zero vector")
    b = a / big
    return b / float(np.linalg.norm(b))


def joints_at_limits(boom: Boom, q: np.ndarray, tol: float = 1e-6) -> list[str]:
    """Names (with the limit hit) of the joints at a limit in q."""
    out = []
    for i, name in enumerate(JOINT_NAMES):
        for lim, word in ((boom.lo[i], "min"), (boom.hi[i], "max")):
            if abs(q[i] - lim) <= tol:
                v = math.degrees(lim) if REVOLUTE[i] else lim
                out.append(f"{name} ({word} {v:g} {'deg' if REVOLUTE[i] else 'm'})")
    return out


def analytic_seed(
    boom: Boom, collar: object, direction: object, q4: float = 0.0, q7: float | None = None
) -> np.ndarray:
    """Analytic first guess q (rad/m) for a hole, for feed roll q4 and feed extension q7."""
    p = _point(collar, "collar")
    u = _unit(direction, "direction")
    q7v = boom.pref[6] if q7 is None else float(q7)
    return analytic_seed_nb(p, u, float(q4), q7v, boom.params.geo, boom.lo, boom.hi)


def ik(
    boom: Boom,
    collar: object,
    direction: object,
    *,
    q0: object | None = None,
    feed_extension: float | None = None,
    feed_roll: float | None = None,
    tol_position: float = 1e-4,
    tol_angle: float = 1e-4,
    max_iter: int = 100,
    damping: float = 0.05,
    null_gain: float = 0.05,
    max_seeds: int = 13,
) -> IKResult:
    """Joint values (rad/m) placing the collar point at `collar` with feed along `direction`.

    collar (m) and direction (any length) are in the boom base frame. q0 warm-starts the
    search; feed_extension (m) sets the preferred compensation stroke (null-space target);
    feed_roll (rad) resolves the redundancy to that feed rotation q4 instead of the boom's
    preferred one: the null-space target, and the first seed is the analytic guess at that
    roll (it replaces q0). Raises UnreachableError if no seed meets tol_position (m) and
    tol_angle (rad).
    """
    p = _point(collar, "collar")
    u = _unit(direction, "direction")
    pref = boom.pref.copy()
    if feed_extension is not None:
        if not boom.lo[6] <= feed_extension <= boom.hi[6]:
            raise ParameterError(
                "feed_extension", feed_extension, f"{boom.lo[6]:g} .. {boom.hi[6]:g} m"
            )
        pref[6] = feed_extension
    warm = np.zeros(7) if q0 is None else np.asarray(q0, dtype=float).reshape(7)
    use_warm = q0 is not None
    if feed_roll is not None:
        if not (math.isfinite(feed_roll) and boom.lo[3] <= feed_roll <= boom.hi[3]):
            raise ParameterError(
                "feed_roll", feed_roll,
                f"{math.degrees(boom.lo[3]):g} .. {math.degrees(boom.hi[3]):g} deg (in rad)",
            )  # fmt: skip
        pref[3] = feed_roll
        warm = analytic_seed_nb(p, u, float(feed_roll), pref[6], boom.params.geo, boom.lo,
                                boom.hi)  # fmt: skip
        use_warm = True
    q, ep, ea, it, ns, status = ik_nb(
        p,
        u,
        warm,
        use_warm,
        boom.params.geo,
        boom.lo,
        boom.hi,
        pref,
        damping,
        null_gain,
        max_iter,
        tol_position,
        tol_angle,
        max_seeds,
    )
    if status != STATUS_OK:
        raise UnreachableError(
            p, u, ep, ea, joints_at_limits(boom, q), q, _reach_reason(boom, p, u)
        )
    return IKResult(q=q, position_error=ep, angle_error=ea, iterations=it, seeds=ns)


def _reach_reason(boom: Boom, p: np.ndarray, u: np.ndarray) -> str:
    """A plain reason when the wrist point is out of the boom's radial reach."""
    L_b, a_f, l_f = boom.params.geo
    r_min = L_b + boom.lo[2]
    r_max = L_b + boom.hi[2]
    # wrist lies within a_f of the feed axis, l_f + q7 behind the collar
    best = math.inf
    for q7 in np.linspace(boom.lo[6], boom.hi[6], 7):
        w = p - (l_f + q7) * u
        best = min(best, abs(float(np.linalg.norm(w))))
    if best - a_f > r_max:
        return (
            f"wrist needed at >= {best - a_f:.2f} m from the boom pivot, boom reaches {r_max:.2f} m"
        )
    if best + a_f < r_min:
        return f"wrist needed within {best + a_f:.2f} m of the boom pivot, boom is >= {r_min:.2f} m"
    return ""


def hold_direction(boom: Boom, q: object, direction: object = (1.0, 0.0, 0.0)) -> np.ndarray:
    """Parallel holding: q with feed tilt q5 and swing q6 set so the feed points along `direction`.

    For q4 = 0 and direction = x_B this is q5 = −q2, q6 = −q1 (jumbo_domain.md §4.3). Keeps q1-q4,
    q7. Raises UnreachableError if the wrist would leave its range.
    """
    qa = np.asarray(q, dtype=float).reshape(7).copy()
    u = _unit(direction, "direction")
    q5, q6 = parallel_wrist_nb(qa, u)
    qa[4] = q5
    qa[5] = q6
    if not (boom.lo[4] <= q5 <= boom.hi[4] and boom.lo[5] <= q6 <= boom.hi[5]):
        T = frames(boom, np.clip(qa, boom.lo, boom.hi))
        names = [JOINT_NAMES[i] for i in (4, 5) if not boom.lo[i] <= qa[i] <= boom.hi[i]]
        ang = math.acos(max(-1.0, min(1.0, float(T[7, :3, 0] @ u))))
        raise UnreachableError(
            T[7, :3, 3],
            u,
            0.0,
            ang,
            names,
            None,
            "parallel holding needs the wrist beyond its range",
        )
    return qa


@njit(cache=True)
def parallel_wrist_nb(q: np.ndarray, u: np.ndarray) -> tuple[float, float]:
    """Compiled parallel holding: (q5, q6) rad pointing the feed along unit u, given q1, q2, q4.

    u_b = R_bᵀ·u with R_b = Rz(q1)·Ry(−q2), w = Rx(q4)ᵀ·u_b; q5 = atan2(w_z, w_x), q6 = asin(w_y).
    """
    c1 = math.cos(q[0])
    s1 = math.sin(q[0])
    c2 = math.cos(q[1])
    s2 = math.sin(q[1])
    # u_b = R_bᵀ·u with R_b = Rz(q1)·Ry(−q2)
    ubx = c1 * c2 * u[0] + s1 * c2 * u[1] + s2 * u[2]
    uby = -s1 * u[0] + c1 * u[1]
    ubz = -c1 * s2 * u[0] - s1 * s2 * u[1] + c2 * u[2]
    c4 = math.cos(q[3])
    s4 = math.sin(q[3])
    wx = ubx
    wy = c4 * uby + s4 * ubz
    wz = -s4 * uby + c4 * ubz
    return math.atan2(wz, wx), math.asin(max(-1.0, min(1.0, wy)))


def hold_path(
    boom: Boom, q_start: object, q_end: object, n: int = 50, direction: object = (1.0, 0.0, 0.0)
) -> np.ndarray:
    """A move in parallel-holding mode, shape (n, 7): q1–q4 and q7 go linearly from q_start to
    q_end while q5, q6 are set at every sample so the feed keeps pointing along `direction`.

    Raises UnreachableError if the wrist would leave its range anywhere on the path.
    """
    if n < 2:
        raise ParameterError("n", n, ">= 2 samples")
    a = np.asarray(q_start, dtype=float).reshape(7)
    b = np.asarray(q_end, dtype=float).reshape(7)
    s = np.linspace(0.0, 1.0, n)[:, None]
    path = (1.0 - s) * a + s * b
    return np.array([hold_direction(boom, q, direction) for q in path])
