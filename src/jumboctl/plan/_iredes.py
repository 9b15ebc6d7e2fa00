"""IREDES drill plan (DRPPlan) XML: a safe, namespace-aware reader and a writer.

Structure (jumbo_domain.md §2.2, after iredes.org/irdocs and two open implementations; the XSD
itself was not available, so this is the documented subset, not a validated schema):

    DRPPlan (ns http://www.iredes.org/xml/DrillRig; IR = http://www.iredes.org/xml)
      IR:GenHead{IR:FileCreateDate, IR:IRversion}, IR:PlanId, IR:PlanName, IR:Comment,
      IR:Project, IR:WorkOrder,
      DrillPosPlan/PositionData/Coordsystem{IR:CoordSysName, IR:TMatrix(4 x IR:Col), IR:CsysType},
      DrillPlan{NumberOfHoles, Hole*{HoleId, HoleName, StartPoint{IR:PointX,Y,Z}, EndPoint{..},
                TypeOfHole, DrillBitDia (mm), MwdOn, HoleOptions}, EquipmentData},
      IR:GenTrailer{IR:FileCloseDate, IR:ChkSum}

Axes in the file (the §2.3 convention): PointX = right, PointY = up, PointZ = into the rock;
in the plan frame (jumboctl.plan._model) that is x_plan = PointZ, y_plan = −PointX,
z_plan = PointY. IR:TMatrix: four IR:Col (column-major 4×4, iredes.org/irdocs/tmatrix.html),
each either four numbers as text or the children IR:x, IR:y, IR:z, IR:w (the form public
writers such as Kirra's IREDESWriter use). The matrix is a rigid transform: its columns 0..2 are
the plan's file axes (right, up, into the rock) in the parent frame, so its third column is the
reference-line direction and its fourth the reference point; the identity is a reference line
along the tunnel axis through the origin. (Files written by jumboctl before 2026-12-16 held the
direction in the first column, a reflection with det < 0; that layout is still read.)

As other tools write DRPPlan, the reader also accepts: CRLF line ends and a byte-order mark; any
namespace prefix (elements are matched by namespace URI); the general IR elements written in the
DrillRig namespace or in none, and EquipmentData with xmlns=""; a DrillPosPlan with its own
GenHead and PlanId, PositionData with PlanIdRef and Bearing; TypeOfHole as "Undefined", an
integer 1-15 or a word; IR:ChkSum in decimal or hexadecimal (with or without 0x), or blank.
The jumboctl extras (hole class, order, look-out; the profile and the round length) are written
in the vendor hook-up points HoleOptions and EquipmentData/IR:OptionData under the namespace
`JC_NS`; TypeOfHole is written as "Undefined" (Kirra's recommendation, jumbo_domain.md §2.2).
IR:ChkSum: CRC-32 of the file with the checksum value written as 0; a mismatch is a warning.

Safety: lxml with resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False
(libxml2's depth and text-size limits), the input size-capped (jumboctl._io), and any DOCTYPE
refused, so no entity is ever expanded and no external resource is fetched. Unknown elements are
kept verbatim (hole and plan extensions) and listed in the plan's warnings; never a crash: every
malformed input raises PlanFormatError naming the file, the element and its line.
"""

from __future__ import annotations

import contextlib
import math
import re
import zlib
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
from lxml import etree

from jumboctl._io import check_count, read_bytes_capped
from jumboctl.errors import ConfigFormatError, ParameterError, PlanFormatError
from jumboctl.plan._model import HOLE_TYPES, MAX_HOLES, DrillPlan, Hole
from jumboctl.plan._profile import TunnelProfile

DR_NS = "http://www.iredes.org/xml/DrillRig"
IR_NS = "http://www.iredes.org/xml"
JC_NS = "urn:jumboctl:drillplan:1"
NSMAP = {None: DR_NS, "IR": IR_NS, "jc": JC_NS}
IR_VERSION = "V 1.0"
_KNOWN_TOP = {
    (IR_NS, "GenHead"), (IR_NS, "PlanId"), (IR_NS, "PlanName"), (IR_NS, "Comment"),
    (IR_NS, "Project"), (IR_NS, "WorkOrder"), (DR_NS, "DrillPosPlan"), (DR_NS, "DrillPlan"),
    (IR_NS, "GenTrailer"),
}  # fmt: skip
_KNOWN_HOLE = {
    "HoleId", "HoleName", "StartPoint", "EndPoint", "TypeOfHole", "DrillBitDia", "MwdOn",
    "HoleOptions",
}  # fmt: skip
_NAME_PREFIX = {"CUT": "cut", "REL": "relief", "CON": "contour", "LIF": "lifter", "STO": "stoping",
                "HEL": "stoping"}  # fmt: skip
_CHK = re.compile(rb"(<(?:[A-Za-z_][\w.-]*:)?ChkSum>)([^<]*)(</(?:[A-Za-z_][\w.-]*:)?ChkSum>)")


def _q(ns: str, tag: str) -> str:
    return f"{{{ns}}}{tag}"


def _label(el: etree._Element) -> str:
    """'IR:PointX' style name of an element for messages."""
    qn = etree.QName(el)
    pre = {DR_NS: "", IR_NS: "IR:", JC_NS: "jc:"}.get(qn.namespace or "", f"{{{qn.namespace}}}")
    return f"{pre}{qn.localname}"


def _parser() -> etree.XMLParser:
    return etree.XMLParser(
        resolve_entities=False,
        no_network=True,
        load_dtd=False,
        dtd_validation=False,
        huge_tree=False,
        remove_comments=True,
        remove_pis=True,
        collect_ids=False,
    )


class _Reader:
    def __init__(self, path: Path) -> None:
        self.path = path
        self.warnings: list[str] = []

    def fail(self, el: etree._Element | None, problem: str) -> PlanFormatError:
        if el is None:
            return PlanFormatError(self.path, None, problem)
        return PlanFormatError(self.path, el.sourceline, problem, element=_label(el))

    def child(self, el: etree._Element, ns: str, tag: str, required: bool = True):  # type: ignore[no-untyped-def]
        found = _children(el, tag)
        if len(found) > 1:
            raise self.fail(found[1], f"more than one {tag} in {_label(el)}")
        if not found:
            if required:
                pre = "IR:" if ns == IR_NS else ""
                raise self.fail(el, f"missing {pre}{tag}")
            return None
        return found[0]

    def text(self, el: etree._Element, ns: str, tag: str, default: str | None = None) -> str:
        c = self.child(el, ns, tag, required=default is None)
        if c is None:
            return default or ""
        if len(c):
            raise self.fail(c, "text expected, found child elements")
        return (c.text or "").strip()

    def number(self, el: etree._Element, ns: str, tag: str, default: float | None = None) -> float:
        c = self.child(el, ns, tag, required=default is None)
        if c is None:
            return float(default)  # type: ignore[arg-type]
        s = (c.text or "").strip()
        try:
            v = float(s)
        except ValueError:
            raise self.fail(c, f"{s!r} is not a number") from None
        if not math.isfinite(v):
            raise self.fail(c, f"{s!r} is not a finite number")
        return v

    def point(self, el: etree._Element) -> np.ndarray:
        x = self.number(el, IR_NS, "PointX")
        y = self.number(el, IR_NS, "PointY")
        z = self.number(el, IR_NS, "PointZ")
        for c in el:
            if not any(_is(c, t) for t in ("PointX", "PointY", "PointZ")):
                self.warnings.append(f"line {c.sourceline}: ignored {_label(c)} in {_label(el)}")
        return file_to_plan(np.array([x, y, z]))


_ANY_NS = (DR_NS, IR_NS, "")


def _children(el: etree._Element, tag: str) -> list[etree._Element]:
    """Children named ``tag`` in the DrillRig, the IR or no namespace (writers differ)."""
    out = []
    for c in el:
        if not isinstance(c.tag, str):
            continue
        qn = etree.QName(c)
        if qn.localname == tag and (qn.namespace or "") in _ANY_NS:
            out.append(c)
    return out


def _is(el: etree._Element, tag: str) -> bool:
    qn = etree.QName(el)
    return qn.localname == tag and (qn.namespace or "") in _ANY_NS


def file_to_plan(p: np.ndarray) -> np.ndarray:
    """File axes (right, up, into the rock) -> plan frame (into the rock, left, up)."""
    p = np.asarray(p, dtype=float)
    return (
        np.array([p[..., 2], -p[..., 0], p[..., 1]]).T
        if p.ndim > 1
        else np.array([p[2], -p[0], p[1]])
    )


def plan_to_file(p: np.ndarray) -> np.ndarray:
    """Plan frame -> file axes (inverse of `file_to_plan`)."""
    p = np.asarray(p, dtype=float)
    return np.array([-p[1], p[2], p[0]])


def _parse(data: bytes, path: Path) -> etree._Element:
    try:
        root = etree.fromstring(data, parser=_parser())
    except etree.XMLSyntaxError as exc:
        line = exc.lineno if getattr(exc, "lineno", None) else None
        msg = exc.msg if getattr(exc, "msg", None) else str(exc)
        raise PlanFormatError(path, line, f"not well-formed XML: {msg}") from None
    except ValueError as exc:  # e.g. an encoding declaration lxml refuses
        raise PlanFormatError(path, None, f"not well-formed XML: {exc}") from None
    tree = root.getroottree()
    if tree.docinfo.doctype or tree.docinfo.internalDTD is not None:
        raise PlanFormatError(
            path, 1, "DOCTYPE / entity declarations are not allowed in a drill plan (refused)"
        )
    for el in root.iter():
        if isinstance(el, etree._Entity):
            raise PlanFormatError(
                path, el.sourceline, f"entity reference &{el.name}; is not allowed (refused)"
            )
    return root


def read_iredes(path: str | Path, limit: int | None = None) -> DrillPlan:
    """Read an IREDES DRPPlan file (module docstring); PlanFormatError if malformed."""
    p = Path(path)
    try:
        data = read_bytes_capped(p, limit)
    except ConfigFormatError as exc:
        raise PlanFormatError(p, exc.line, exc.problem) from exc
    return iredes_from_bytes(data, p)


def iredes_from_bytes(data: bytes, path: str | Path = "<bytes>") -> DrillPlan:
    """Parse IREDES DRPPlan bytes (``path`` names the source in errors)."""
    p = Path(path)
    if b"<!DOCTYPE" in data[:4096] or b"<!ENTITY" in data:
        # refuse before parsing: nothing in a DTD is ever looked at
        line = data[: max(data.find(b"<!DOCTYPE"), data.find(b"<!ENTITY"), 0)].count(b"\n") + 1
        raise PlanFormatError(
            p, line, "DOCTYPE / entity declarations are not allowed in a drill plan (refused)"
        )
    try:  # before parsing: every element starts with '<', a plan has ~20 per hole
        check_count(data.count(b"<"), 40 * MAX_HOLES + 1000, "XML tags", p)
    except ConfigFormatError as exc:
        raise PlanFormatError(p, None, exc.problem) from exc
    root = _parse(data, p)
    rd = _Reader(p)
    qn = etree.QName(root)
    if qn.localname != "DRPPlan" or (qn.namespace or "") not in (DR_NS, ""):
        raise rd.fail(
            root,
            f"root element is {{{qn.namespace}}}{qn.localname}; expected DRPPlan in {DR_NS}",
        )
    _check_crc(data, rd)
    known_top = {t for _ns, t in _KNOWN_TOP}
    unknown = [c for c in root if not any(_is(c, t) for t in known_top)]
    for c in unknown:
        rd.warnings.append(f"line {c.sourceline}: kept unknown element {_label(c)}")
    extensions = tuple(etree.tostring(c, encoding="unicode").strip() for c in unknown)
    plan_el = rd.child(root, DR_NS, "DrillPlan")
    ref_point, ref_dir = _read_position(root, rd)
    profile, round_length = _read_equipment(plan_el, rd)
    holes = []
    hole_els = _children(plan_el, "Hole")
    if not hole_els:
        raise rd.fail(plan_el, "no Hole elements")
    n_decl = rd.child(plan_el, DR_NS, "NumberOfHoles", required=False)
    if n_decl is not None:
        try:
            n_val = int((n_decl.text or "").strip())
        except ValueError:
            raise rd.fail(n_decl, f"{n_decl.text!r} is not an integer") from None
        if n_val != len(hole_els):
            rd.warnings.append(
                f"line {n_decl.sourceline}: NumberOfHoles = {n_val}, file has {len(hole_els)}"
            )
    for k, hel in enumerate(hole_els):
        holes.append(_read_hole(hel, k, rd))
    for c in plan_el:
        if not isinstance(c.tag, str):
            continue
        if etree.QName(c).localname not in {"Hole", "NumberOfHoles", "EquipmentData"}:
            rd.warnings.append(f"line {c.sourceline}: ignored {_label(c)} in DrillPlan")
    if round_length is None:
        round_length = float(np.median([h.toe[0] for h in holes]))
    try:
        return DrillPlan(
            holes=tuple(holes),
            plan_id=rd.text(root, IR_NS, "PlanId", default="") or "PLAN",
            name=rd.text(root, IR_NS, "PlanName", default=""),
            comment=rd.text(root, IR_NS, "Comment", default=""),
            project=rd.text(root, IR_NS, "Project", default=""),
            work_order=rd.text(root, IR_NS, "WorkOrder", default=""),
            round_length=round_length,
            profile=profile,
            reference_point=ref_point,
            reference_direction=ref_dir,
            extensions=extensions,
            warnings=tuple(rd.warnings),
        )
    except ParameterError as exc:
        raise rd.fail(plan_el, str(exc)) from exc


def _check_crc(data: bytes, rd: _Reader) -> None:
    m = _CHK.search(data)
    if m is None:
        return
    s = m.group(2).strip().decode("ascii", "replace")
    if s in ("", "0"):
        return
    readings: set[int] = set()  # decimal (Epiroc, jumboctl) or hexadecimal (Kirra's option)
    for base, text in ((10, s), (16, s[2:] if s.lower().startswith("0x") else s)):
        with contextlib.suppress(ValueError):
            readings.add(int(text, base))
    if not readings:
        rd.warnings.append(f"IR:ChkSum {s!r} is not a number (not checked)")
        return
    got = zlib.crc32(data[: m.start(2)] + b"0" + data[m.end(2) :]) & 0xFFFFFFFF
    if got not in readings:
        rd.warnings.append(f"IR:ChkSum {s} does not match the CRC-32 {got} of the file")


def _read_position(root: etree._Element, rd: _Reader) -> tuple[np.ndarray, np.ndarray]:
    pos = rd.child(root, DR_NS, "DrillPosPlan", required=False)
    ident = (np.zeros(3), np.array([1.0, 0.0, 0.0]))
    if pos is None:
        return ident
    pd = rd.child(pos, DR_NS, "PositionData", required=False)
    cs = None if pd is None else rd.child(pd, DR_NS, "Coordsystem", required=False)
    tm = None if cs is None else rd.child(cs, IR_NS, "TMatrix", required=False)
    if tm is None:
        return ident
    cols = _children(tm, "Col")
    if len(cols) != 4:
        raise rd.fail(tm, f"{len(cols)} IR:Col elements; 4 expected")
    T = np.zeros((4, 4))
    for j, c in enumerate(cols):
        T[:, j] = _tmatrix_col(c, rd)
    if abs(T[3, 3]) < 1e-12 or np.any(np.abs(T[:3, :3]) > 1.0 + 1e-6):
        raise rd.fail(tm, "not a rigid transform (rotation entries within ±1, w = 1 expected)")
    R = T[:3, :3]
    legacy = float(np.linalg.det(R)) < 0  # jumboctl's first layout: direction in column 0
    d = file_to_plan(T[:3, 0] if legacy else T[:3, 2])
    if np.linalg.norm(d) < 1e-9:
        raise rd.fail(tm, "the reference direction (third column) is zero")
    return file_to_plan(T[:3, 3] / T[3, 3]), d / np.linalg.norm(d)


def _tmatrix_col(c: etree._Element, rd: _Reader) -> np.ndarray:
    """One IR:Col: four numbers as text, or the children IR:x, IR:y, IR:z, IR:w."""
    kids = [k for k in c if isinstance(k.tag, str)]
    if kids:
        vals = [rd.number(c, IR_NS, t) for t in ("x", "y", "z", "w")]
        extra = [k for k in kids if not any(_is(k, t) for t in ("x", "y", "z", "w"))]
        if extra:
            raise rd.fail(extra[0], "unexpected element in IR:Col (IR:x, IR:y, IR:z, IR:w)")
        return np.array(vals)
    parts = (c.text or "").split()
    if len(parts) != 4:
        raise rd.fail(c, f"{len(parts)} numbers; 4 expected (or IR:x, IR:y, IR:z, IR:w)")
    try:
        v = np.array([float(x) for x in parts])
    except ValueError:
        raise rd.fail(c, f"{c.text!r} is not 4 numbers") from None
    if not np.all(np.isfinite(v)):
        raise rd.fail(c, f"{c.text!r} holds a non-finite number")
    return v


def _jc_options(el: etree._Element | None) -> dict[str, str]:
    out: dict[str, str] = {}
    if el is None:
        return out
    for c in el.iter(_q(JC_NS, "*")):
        if len(c) == 0:
            out[etree.QName(c).localname] = (c.text or "").strip()
    return out


def _read_equipment(
    plan_el: etree._Element, rd: _Reader
) -> tuple[TunnelProfile | None, float | None]:
    eq = rd.child(plan_el, DR_NS, "EquipmentData", required=False)
    if eq is None:
        return None, None
    opts = _jc_options(eq)
    prof = None
    rl = None
    prof_el = next(iter(eq.iter(_q(JC_NS, "Profile"))), None)
    if prof_el is not None:
        try:
            ar = prof_el.get("arch_radius_m")
            prof = TunnelProfile(
                shape=prof_el.get("shape", "horseshoe"),  # type: ignore[arg-type]
                width=float(prof_el.get("width_m", "nan")),
                height=float(prof_el.get("height_m", "nan")),
                arch_radius=None if ar in (None, "") else float(ar),
            )
        except (ValueError, ParameterError) as exc:
            raise rd.fail(prof_el, f"bad profile: {exc}") from None
    if "RoundLength" in opts:
        try:
            rl = float(opts["RoundLength"])
        except ValueError:
            raise rd.fail(eq, f"jc:RoundLength {opts['RoundLength']!r} is not a number") from None
        if not math.isfinite(rl):
            raise rd.fail(eq, "jc:RoundLength is not finite")
    return prof, rl


def _read_hole(hel: etree._Element, k: int, rd: _Reader) -> Hole:
    hid = rd.text(hel, DR_NS, "HoleId", default="") or str(k + 1)
    name = rd.text(hel, DR_NS, "HoleName", default="")
    collar = rd.point(rd.child(hel, DR_NS, "StartPoint"))
    toe = rd.point(rd.child(hel, DR_NS, "EndPoint"))
    dia_mm = rd.number(hel, DR_NS, "DrillBitDia", default=45.0)
    mwd_s = rd.text(hel, DR_NS, "MwdOn", default="1")
    toh = rd.text(hel, DR_NS, "TypeOfHole", default="Undefined")
    opts_el = rd.child(hel, DR_NS, "HoleOptions", required=False)
    opts = _jc_options(opts_el)
    htype = opts.get("HoleClass")
    if htype is None:
        if toh.lower() in HOLE_TYPES:
            htype = toh.lower()
        else:  # "Undefined", an integer code 1-15 or a vendor word: the name decides
            htype = _NAME_PREFIX.get(name[:3].upper(), "stoping")
    if htype not in HOLE_TYPES:
        raise rd.fail(opts_el, f"jc:HoleClass {htype!r}; allowed: {', '.join(HOLE_TYPES)}")
    order = None
    if "Order" in opts:
        if not opts["Order"].isdigit():
            raise rd.fail(opts_el, f"jc:Order {opts['Order']!r} is not an integer >= 0")
        order = int(opts["Order"])
    lookout = None
    if "LookoutDeg" in opts:
        try:
            lookout = math.radians(float(opts["LookoutDeg"]))
        except ValueError:
            raise rd.fail(
                opts_el, f"jc:LookoutDeg {opts['LookoutDeg']!r} is not a number"
            ) from None
    ext = []
    for c in hel:
        if not any(_is(c, t) for t in _KNOWN_HOLE):
            rd.warnings.append(
                f"line {c.sourceline}: kept unknown element {_label(c)} in Hole {hid}"
            )
            ext.append(etree.tostring(c, encoding="unicode").strip())
    if opts_el is not None:
        for c in opts_el:
            if etree.QName(c).namespace != JC_NS:
                ext.append(etree.tostring(c, encoding="unicode").strip())
    try:
        return Hole(
            hole_id=hid, hole_type=htype, collar=collar, toe=toe,  # type: ignore[arg-type]
            diameter=dia_mm / 1000.0, order=order, lookout=lookout, name=name,
            mwd=mwd_s not in ("0", "false", "False"), extensions=tuple(ext),
        )  # fmt: skip
    except ParameterError as exc:
        raise rd.fail(hel, str(exc)) from exc


# ---------------------------------------------------------------------------------- writer


def _sub(parent: etree._Element, ns: str, tag: str, text: str | None = None) -> etree._Element:
    el = etree.SubElement(parent, _q(ns, tag))
    if text is not None:
        el.text = text
    return el


def _fmt(v: float) -> str:
    return repr(float(v))


def _point(parent: etree._Element, tag: str, p_plan: np.ndarray) -> None:
    el = _sub(parent, DR_NS, tag)
    f = plan_to_file(p_plan)
    for name, v in zip(("PointX", "PointY", "PointZ"), f, strict=True):
        _sub(el, IR_NS, name, _fmt(v))


def _extension(parent: etree._Element, text: str) -> None:
    with contextlib.suppress(etree.XMLSyntaxError):  # kept text came from a parse
        parent.append(etree.fromstring(text.encode("utf-8"), parser=_parser()))


def iredes_bytes(plan: DrillPlan, created: datetime | None = None) -> bytes:
    """The plan as IREDES DRPPlan XML bytes (UTF-8), with the CRC-32 checksum filled in."""
    when = (created or datetime.now(UTC)).strftime("%Y-%m-%dT%H:%M:%S")
    root = etree.Element(_q(DR_NS, "DRPPlan"), nsmap=NSMAP)
    root.set("IRVersion", IR_VERSION)
    root.set("IRDownwCompat", IR_VERSION)
    head = _sub(root, IR_NS, "GenHead")
    _sub(head, IR_NS, "FileCreateDate", when)
    _sub(head, IR_NS, "IRversion", IR_VERSION).set("DownwCompat", IR_VERSION)
    _sub(root, IR_NS, "PlanId", plan.plan_id)
    _sub(root, IR_NS, "PlanName", plan.name)
    _sub(root, IR_NS, "Comment", plan.comment)
    _sub(root, IR_NS, "Project", plan.project)
    _sub(root, IR_NS, "WorkOrder", plan.work_order)
    pos = _sub(root, DR_NS, "DrillPosPlan")
    pos.set("IRVersion", IR_VERSION)
    pos.set("IRDownwCompat", IR_VERSION)
    cs = _sub(_sub(pos, DR_NS, "PositionData"), DR_NS, "Coordsystem")
    _sub(cs, IR_NS, "CoordSysName", "tunnel-face-local")
    tm = _sub(cs, IR_NS, "TMatrix")
    d = plan_to_file(plan.reference_direction)
    up = np.array([0.0, 1.0, 0.0])
    side = np.cross(up, d)
    side = side / np.linalg.norm(side) if np.linalg.norm(side) > 1e-9 else np.array([1.0, 0, 0])
    up2 = np.cross(d, side)
    T = np.eye(4)  # columns: the plan's right, up, into-the-rock axes, then the point
    T[:3, 0], T[:3, 1], T[:3, 2] = side, up2, d
    T[:3, 3] = plan_to_file(plan.reference_point)
    for j in range(4):
        _sub(tm, IR_NS, "Col", " ".join(_fmt(v) for v in T[:, j]))
    _sub(cs, IR_NS, "CsysType", "L")
    dp = _sub(root, DR_NS, "DrillPlan")
    _sub(dp, DR_NS, "NumberOfHoles", str(plan.n_holes))
    for h in plan.holes:
        he = _sub(dp, DR_NS, "Hole")
        _sub(he, DR_NS, "HoleId", h.hole_id)
        _sub(he, DR_NS, "HoleName", h.name or h.hole_id)
        _point(he, "StartPoint", h.collar)
        _point(he, "EndPoint", h.toe)
        _sub(he, DR_NS, "TypeOfHole", "Undefined")
        _sub(he, DR_NS, "DrillBitDia", _fmt(h.diameter * 1000.0))
        _sub(he, DR_NS, "MwdOn", "1" if h.mwd else "0")
        opts = _sub(he, DR_NS, "HoleOptions")
        _sub(opts, JC_NS, "HoleClass", h.hole_type)
        if h.order is not None:
            _sub(opts, JC_NS, "Order", str(h.order))
        if h.lookout is not None:
            _sub(opts, JC_NS, "LookoutDeg", _fmt(math.degrees(h.lookout)))
        for x in h.extensions:
            _extension(he, x)
    eq = _sub(dp, DR_NS, "EquipmentData")
    od = _sub(eq, IR_NS, "OptionData")
    _sub(od, JC_NS, "RoundLength", _fmt(plan.round_length))
    if plan.profile is not None:
        pe = _sub(od, JC_NS, "Profile")
        pe.set("shape", plan.profile.shape)
        pe.set("width_m", _fmt(plan.profile.width))
        pe.set("height_m", _fmt(plan.profile.height))
        if plan.profile.arch_radius is not None:
            pe.set("arch_radius_m", _fmt(plan.profile.arch_radius))
    for x in plan.extensions:
        _extension(root, x)
    tr = _sub(root, IR_NS, "GenTrailer")
    _sub(tr, IR_NS, "FileCloseDate", when)
    _sub(tr, IR_NS, "ChkSum", "0")
    data = etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
    crc = zlib.crc32(data) & 0xFFFFFFFF
    m = _CHK.search(data)
    assert m is not None
    return data[: m.start(2)] + str(crc).encode() + data[m.end(2) :]
