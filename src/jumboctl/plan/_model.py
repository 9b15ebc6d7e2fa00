"""The drill plan model: holes in the tunnel (face) frame, the profile, the reference line.

Plan frame (the tunnel frame N of jumboctl.boom placement): x along the tunnel axis INTO the
rock, 0 at the face (navigation plane); y to the left of the centreline; z up, 0 at the floor
(grade). A hole is the straight line from its collar (start point) to its toe (end point), so
direction = (toe − collar)/|toe − collar| and length = |toe − collar| (jumbo_domain.md §2.2).
The reference line is the tunnel (laser) line the rig is positioned against: a point on it and
its direction, in the plan frame. SI inside: m, rad; mm and degrees only in the file forms.

Limits (checked on construction, so every reader and every path -- CLI, HMI upload, API --
applies the same ones): coordinates finite and within ±`MAX_COORD` m (nothing overflows a
double later); collars not behind the face by more than `FACE_TOLERANCE`; hole length at most
`MAX_LENGTH`; the reference direction within 60° of the tunnel axis and pointing into the rock
(+x), as the laser positioning requires; at most `MAX_HOLES` holes. Text fields: ids are 1-64
characters of letters, digits, space and ``_ - . : / + # ( )`` (they become CSV cells, C / ST
comments, XML text and Markdown table cells); names and project fields have no control
characters and at most 256 characters; comments may hold newlines (XML and JSON escape them;
the CSV form does not carry them), no other control characters, at most 4096 characters.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from jumboctl.errors import ParameterError
from jumboctl.plan._profile import TunnelProfile

HoleType = Literal["cut", "stoping", "contour", "lifter", "relief"]
HOLE_TYPES: tuple[str, ...] = ("cut", "stoping", "contour", "lifter", "relief")
# drilling precedence rank for "cut first, contour last" (relief holes belong to the cut)
TYPE_RANK: dict[str, int] = {"relief": 0, "cut": 0, "stoping": 1, "lifter": 1, "contour": 2}
MIN_LENGTH = 0.1  # m
MAX_LENGTH = 40.0  # m, longer than any face round (round_length <= 30 m)
DIAMETER_RANGE = (0.02, 0.3)  # m
MAX_COORD = 1.0e5  # m, |coordinate| in the plan frame
FACE_TOLERANCE = 1.0  # m, how far a collar may stand behind the face plane x = 0
MAX_HOLES = 5000
_ID = re.compile(r"[A-Za-z0-9 _.:/+#()-]{1,64}")
_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f\u2028\u2029]")
_CONTROL_BUT_NEWLINE = re.compile(r"[\x00-\x08\x0b-\x1f\x7f-\x9f\u2028\u2029]")


def _vec3(v: object, key: str) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float).ravel()
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(key, v, "3 finite numbers (m)") from None
    if a.shape != (3,) or not np.all(np.isfinite(a)) or np.any(np.abs(a) > MAX_COORD):
        raise ParameterError(key, v, f"3 finite numbers within ±{MAX_COORD:g} m")
    a = a.copy()
    a.setflags(write=False)
    return a


def check_id(value: object, key: str) -> str:
    """An id (plan or hole): 1-64 of letters, digits, space and _ - . : / + # ( )."""
    if not isinstance(value, str) or not _ID.fullmatch(value) or value != value.strip():
        raise ParameterError(
            key, value, "1-64 letters, digits, spaces and _ - . : / + # ( ) (no leading or "
            "trailing space)",
        )  # fmt: skip
    return value


def check_text(value: object, key: str, max_len: int = 256, newlines: bool = False) -> str:
    """A free-text field: no control characters (newlines only if allowed), at most max_len."""
    bad = _CONTROL_BUT_NEWLINE if newlines else _CONTROL
    if not isinstance(value, str) or len(value) > max_len or bad.search(value):
        allowed = f"text of at most {max_len} characters without control characters"
        raise ParameterError(key, value if not isinstance(value, str) else value[:80],
                             allowed + (" (newlines allowed)" if newlines else ""))  # fmt: skip
    return value


@dataclass(frozen=True, eq=False)
class Hole:
    """One blasthole: id, type, collar and toe (m, plan frame), diameter (m), drilling order.

    lookout: the designed look-out angle (rad) if any (the direction already holds it);
    extensions: unknown XML elements of the hole, kept verbatim for export.
    """

    hole_id: str
    hole_type: HoleType
    collar: np.ndarray
    toe: np.ndarray
    diameter: float = 0.045
    order: int | None = None
    lookout: float | None = None
    name: str = ""
    mwd: bool = True
    extensions: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        check_id(self.hole_id, "hole_id")
        key = f"hole[{self.hole_id}]"
        check_text(self.name, f"{key}.name")
        if self.hole_type not in HOLE_TYPES:
            raise ParameterError(f"{key}.type", self.hole_type, " | ".join(HOLE_TYPES))
        object.__setattr__(self, "collar", _vec3(self.collar, f"{key}.collar"))
        object.__setattr__(self, "toe", _vec3(self.toe, f"{key}.toe"))
        d = self.diameter
        lo, hi = DIAMETER_RANGE
        if not (isinstance(d, int | float) and math.isfinite(d) and lo <= d <= hi):
            raise ParameterError(f"{key}.diameter", d, f"{lo * 1000:g} .. {hi * 1000:g} mm")
        if not MIN_LENGTH <= self.length <= MAX_LENGTH:
            raise ParameterError(
                f"{key}.length", self.length, f"{MIN_LENGTH} .. {MAX_LENGTH:g} m (toe != collar)"
            )
        if self.collar[0] < -FACE_TOLERANCE:
            raise ParameterError(
                f"{key}.collar.x", float(self.collar[0]),
                f">= -{FACE_TOLERANCE:g} m (the face is at x = 0; a collar further back is behind "
                "the face)",
            )  # fmt: skip
        if self.direction[0] <= 0.5:
            raise ParameterError(
                f"{key}.direction", self.direction.tolist(),
                "pointing into the rock (+x) within 60 deg of the tunnel axis",
            )  # fmt: skip
        if self.lookout is not None and not (
            math.isfinite(self.lookout) and 0.0 <= self.lookout < math.pi / 3
        ):
            raise ParameterError(f"{key}.lookout", self.lookout, "0 <= lookout < 60 deg")
        if self.order is not None and (not isinstance(self.order, int) or self.order < 0):
            raise ParameterError(f"{key}.order", self.order, "an integer >= 0")

    @property
    def length(self) -> float:
        """Hole length |toe − collar| (m)."""
        return float(np.linalg.norm(self.toe - self.collar))

    @property
    def direction(self) -> np.ndarray:
        """Unit drilling direction (toe − collar)/length."""
        return (self.toe - self.collar) / max(self.length, 1e-300)

    @property
    def angle_to_axis(self) -> float:
        """Angle between the hole and the tunnel axis (rad)."""
        return math.acos(min(1.0, float(self.direction[0])))

    def with_(self, **changes: object) -> Hole:
        """A copy with fields changed (validated again)."""
        return replace(self, **changes)  # type: ignore[arg-type]

    def to_dict(self) -> dict[str, object]:
        """JSON form (mm and degrees at the edge)."""
        return {
            "id": self.hole_id,
            "type": self.hole_type,
            "name": self.name,
            "collar_m": [float(v) for v in self.collar],
            "toe_m": [float(v) for v in self.toe],
            "diameter_mm": round(self.diameter * 1000.0, 6),
            "order": self.order,
            "lookout_deg": None if self.lookout is None else math.degrees(self.lookout),
            "mwd": self.mwd,
        }


@dataclass(frozen=True, eq=False)
class DrillPlan:
    """A face drill plan (module docstring for the frame).

    round_length: the planned hole depth along the tunnel axis (m); reference_point and
    reference_direction: the reference (laser) line in the plan frame; extensions: unknown
    plan-level XML elements kept for export; warnings: what a reader reported (not saved).
    """

    holes: tuple[Hole, ...]
    plan_id: str = "PLAN"
    name: str = ""
    round_length: float = 4.5
    profile: TunnelProfile | None = None
    reference_point: np.ndarray = field(default_factory=lambda: np.zeros(3))
    reference_direction: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    comment: str = ""
    project: str = ""
    work_order: str = ""
    extensions: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "holes", tuple(self.holes))
        if not self.holes:
            raise ParameterError("holes", 0, "at least one hole")
        if len(self.holes) > MAX_HOLES:
            raise ParameterError("holes", len(self.holes), f"at most {MAX_HOLES} holes")
        check_id(self.plan_id, "plan_id")
        for k in ("name", "project", "work_order"):
            check_text(getattr(self, k), k)
        check_text(self.comment, "comment", 4096, newlines=True)
        ids = [h.hole_id for h in self.holes]
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            raise ParameterError("holes.id", dup[:5], "unique hole ids")
        rl = self.round_length
        if not (isinstance(rl, int | float) and math.isfinite(rl) and 0.3 <= rl <= 30.0):
            raise ParameterError("round_length", rl, "0.3 .. 30 m")
        object.__setattr__(self, "reference_point", _vec3(self.reference_point, "reference_point"))
        d = _vec3(self.reference_direction, "reference_direction")
        n = float(np.linalg.norm(d))
        if n < 1e-9:
            raise ParameterError("reference_direction", d.tolist(), "a non-zero vector")
        if d[0] / n < 0.5:
            raise ParameterError(
                "reference_direction", d.tolist(),
                "pointing into the rock (+x) within 60 deg of the tunnel axis (the laser line "
                "the rig is positioned against)",
            )  # fmt: skip
        object.__setattr__(self, "reference_direction", _vec3(d / n, "reference_direction"))

    @property
    def n_holes(self) -> int:
        """Number of holes."""
        return len(self.holes)

    def hole(self, hole_id: str) -> Hole:
        """The hole with this id; ParameterError otherwise."""
        for h in self.holes:
            if h.hole_id == hole_id:
                return h
        raise ParameterError("hole_id", hole_id, "an id of this plan")

    def collars(self) -> np.ndarray:
        """Collar points (n, 3) m."""
        return np.array([h.collar for h in self.holes])

    def toes(self) -> np.ndarray:
        """Toe points (n, 3) m."""
        return np.array([h.toe for h in self.holes])

    def directions(self) -> np.ndarray:
        """Unit directions (n, 3)."""
        return np.array([h.direction for h in self.holes])

    def types(self) -> list[str]:
        """Hole types in plan order."""
        return [h.hole_type for h in self.holes]

    def with_holes(self, holes: object) -> DrillPlan:
        """A copy with another hole list."""
        return replace(self, holes=tuple(holes))  # type: ignore[arg-type]

    def ordered(self) -> DrillPlan:
        """Holes sorted by their `order` (holes without one keep their place after them)."""
        keyed = sorted(
            enumerate(self.holes),
            key=lambda ih: (ih[1].order is None, ih[1].order or 0, ih[0]),
        )
        return self.with_holes(h for _, h in keyed)

    def summary(self) -> dict[str, object]:
        """Counts, sizes and extents (SI; JSON-able)."""
        counts = {t: 0 for t in HOLE_TYPES}
        for h in self.holes:
            counts[h.hole_type] += 1
        c = self.collars()
        lengths = np.array([h.length for h in self.holes])
        drilled = [h for h in self.holes if h.hole_type != "relief"]
        out: dict[str, object] = {
            "plan_id": self.plan_id,
            "name": self.name,
            "holes": self.n_holes,
            "by_type": counts,
            "round_length_m": self.round_length,
            "drill_metres_m": round(float(lengths.sum()), 4),
            "length_m": {"min": float(lengths.min()), "max": float(lengths.max())},
            "collar_extents_m": {
                "y_min": float(c[:, 1].min()), "y_max": float(c[:, 1].max()),
                "z_min": float(c[:, 2].min()), "z_max": float(c[:, 2].max()),
            },
            "charged_holes": len(drilled),
        }  # fmt: skip
        if self.profile is not None:
            a = self.profile.area()
            out["profile"] = self.profile.to_dict()
            out["area_m2"] = round(a, 4)
            out["holes_per_m2"] = round(self.n_holes / a, 4)
        return out

    def to_dict(self) -> dict[str, object]:
        """The plan's JSON form (see jumboctl.plan._forms)."""
        return {
            "format": "jumboctl-drillplan",
            "version": 1,
            "plan_id": self.plan_id,
            "name": self.name,
            "comment": self.comment,
            "project": self.project,
            "work_order": self.work_order,
            "round_length_m": self.round_length,
            "profile": None if self.profile is None else self.profile.to_dict(),
            "reference_point_m": [float(v) for v in self.reference_point],
            "reference_direction": [float(v) for v in self.reference_direction],
            "holes": [h.to_dict() for h in self.holes],
        }


@dataclass(frozen=True)
class Finding:
    """One result of `validate_plan`: level 'error' | 'warning', hole id (or ''), message."""

    level: Literal["error", "warning"]
    hole_id: str
    message: str

    def to_dict(self) -> dict[str, str]:
        """JSON form."""
        return {"level": self.level, "hole": self.hole_id, "message": self.message}


def validate_plan(plan: DrillPlan, *, profile_tolerance: float = 0.05) -> list[Finding]:
    """Plan checks beyond the model's own: collars inside the profile, holes not crossing,
    toes near the round length, relief holes present for a cut.

    profile_tolerance (m): how far a collar may stand outside the profile before it is an error.
    """
    out: list[Finding] = []
    prof = plan.profile
    for h in plan.holes:
        if prof is not None:
            d = prof.distance_inside(float(h.collar[1]), float(h.collar[2]))
            if d < -profile_tolerance:
                out.append(Finding("error", h.hole_id, f"collar {-d:.3f} m outside the profile"))
            dt = prof.distance_inside(float(h.toe[1]), float(h.toe[2]))
            if h.hole_type in ("cut", "relief", "stoping") and dt < -profile_tolerance:
                out.append(Finding("warning", h.hole_id, f"toe {-dt:.3f} m outside the profile"))
        depth = float(h.toe[0])  # face at x = 0
        if abs(depth - plan.round_length) > 0.25 * plan.round_length:
            out.append(
                Finding(
                    "warning",
                    h.hole_id,
                    f"toe at {depth:.2f} m, round length {plan.round_length:.2f} m",
                )
            )
    c = plan.collars()
    n = len(c)
    if n > 1:
        diff = c[:, None, 1:] - c[None, :, 1:]
        dist = np.hypot(diff[..., 0], diff[..., 1])
        np.fill_diagonal(dist, np.inf)
        dia = np.array([h.diameter for h in plan.holes])
        lim = 0.5 * (dia[:, None] + dia[None, :])
        i_s, j_s = np.nonzero(np.triu(dist < lim, 1))
        for i, j in zip(i_s, j_s, strict=True):
            out.append(
                Finding(
                    "error",
                    plan.holes[i].hole_id,
                    f"collar overlaps hole {plan.holes[j].hole_id} "
                    f"({dist[i, j] * 1000:.0f} mm apart)",
                )
            )
    types = set(plan.types())
    if "cut" in types and "relief" not in types:
        out.append(Finding("warning", "", "a cut without relief (empty) holes"))
    return out
