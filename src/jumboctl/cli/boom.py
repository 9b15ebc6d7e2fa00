"""`jumboctl boom`: forward/inverse kinematics, coverage and drawings of the jumbo boom.

Thin layer over jumboctl.boom. Joint values on the command line: degrees for revolute joints
(q1 swing, q2 lift, q4 rotation, q5 tilt, q6 swing), metres for prismatic ones (q3 boom
extension, q7 feed extension); positions in metres in the boom base frame (x forward along the
tunnel axis, y left, z up, origin at the boom root pivot). Exit status: 0 ok, 1 unreachable hole,
2 bad argument or file.
"""

from __future__ import annotations

import contextlib
import math
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from jumboctl._json import dump_json as _dump
from jumboctl._json import os_error_text as _os_error_text
from jumboctl._outputs import check_output_target, save_figure
from jumboctl.errors import JumboctlError

app = typer.Typer(
    name="boom",
    help="Boom kinematics: fk, ik, coverage, draw (degrees and metres at the edge).",
    no_args_is_help=True,
    add_completion=False,
)

_NUMERIC_ARGS = {"ignore_unknown_options": True, "allow_interspersed_args": True}

#: Largest face grid `boom coverage` accepts (one IK-free reach test per point, ~10 us each).
MAX_GRID_POINTS = 250_000

#: Largest face width, height or stand-off (m): far beyond any tunnel face or boom reach.
MAX_FACE_M = 100.0

#: Largest |coordinate| of a collar point or a rig position (m): a 100 km tunnel frame.
MAX_COORD_M = 1.0e5
#: Tables are wider than a default 80-column pipe; never wrap joint names.
_MIN_WIDTH = 110

JsonOpt = Annotated[bool, typer.Option("--json", help="Print machine-readable JSON.")]
BoomOpt = Annotated[
    Path | None, typer.Option("--boom", help="Boom TOML file (default: packaged mid-size boom).")
]
QArgs = Annotated[
    list[float],
    typer.Argument(
        metavar="Q1 ... Q7",
        help="7 joint values: q1 swing, q2 lift (deg), q3 extension (m), q4 rotation, q5 tilt, "
        "q6 swing (deg), q7 feed extension (m).",
    ),
]
TravelOpt = Annotated[
    float, typer.Option("--travel", help="Rock-drill travel on the feed (m, 0 = bit at collar).")
]


@contextlib.contextmanager
def _clean_errors() -> Iterator[None]:
    """Expected errors -> one stderr line and exit status 2."""
    from jumboctl.boom._ik import UnreachableError

    try:
        yield
    except UnreachableError:
        raise
    except OSError as exc:
        typer.echo(f"error: {_os_error_text(exc)}", err=True)
        raise typer.Exit(2) from None
    except (JumboctlError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None


def _console() -> Console:
    return Console(width=max(Console().width, _MIN_WIDTH))


_Q_KEY = re.compile(r"^q\[(\d)\]")


def _check_q(boom: Any, q: np.ndarray) -> np.ndarray:
    """boom.check_q with the 1-based argument names of the command line (Q1 .. Q7)."""
    from jumboctl.errors import ParameterError

    try:
        return boom.check_q(q)
    except ParameterError as exc:
        m = _Q_KEY.match(exc.key)
        if m is None:
            raise
        i = int(m.group(1))
        key = f"Q{i + 1}{exc.key[m.end() :]}"  # the value is already in edge units (deg, m)
        raise ParameterError(key, exc.value, exc.allowed) from None


def _check_travel(boom: Any, travel: float) -> None:
    from jumboctl.errors import ParameterError

    if not 0.0 <= travel <= boom.params.drill[3]:
        raise ParameterError("--travel", travel, f"0 .. {boom.params.drill[3]:g} m")


def _check_vector(key: str, v: tuple[float, ...], allowed: str) -> None:
    from jumboctl.errors import ParameterError

    if not all(math.isfinite(c) for c in v):
        raise ParameterError(key, list(v), allowed)


def _check_bounded(key: str, v: tuple[float, ...], bound: float, unit: str) -> None:
    from jumboctl.errors import ParameterError

    if not all(abs(c) <= bound for c in v):
        raise ParameterError(key, list(v), f"each |value| <= {bound:g} {unit}")


def _load(path: Path | None) -> Any:
    from jumboctl.boom._model import load_boom

    return load_boom(path)


def _q(values: list[float]) -> np.ndarray:
    from jumboctl.boom._model import q_from_edge
    from jumboctl.errors import ParameterError

    if len(values) != 7:
        raise ParameterError("Q1 ... Q7", values, "exactly 7 joint values")
    return q_from_edge(values)


def _r(v: Any, n: int = 6) -> Any:
    arr = np.asarray(v, dtype=float)
    arr = np.round(arr, n) + 0.0  # + 0.0 turns -0.0 into 0.0
    return arr.tolist() if arr.ndim else float(arr)


def _joint_table(boom: Any, q: np.ndarray) -> list[dict[str, Any]]:
    from jumboctl.boom._cylinders import ACTUATOR_NAMES, joints_to_actuators
    from jumboctl.boom._loads import holding_forces
    from jumboctl.boom._model import JOINT_NAMES, REVOLUTE

    motor = {3}  # the feed-rotation motor: an angle and a torque

    s = joints_to_actuators(boom, q)
    tau, F = holding_forces(boom, q)
    rows = []
    for i, name in enumerate(JOINT_NAMES):
        rows.append(
            {
                "joint": name,
                "value": _r(math.degrees(q[i]) if REVOLUTE[i] else q[i]),
                "unit": "deg" if REVOLUTE[i] else "m",
                "actuator": ACTUATOR_NAMES[i],
                "actuator_value": _r(math.degrees(s[i]) if i in motor else s[i]),
                "actuator_unit": "deg" if i in motor else "m",
                "holding_torque": _r(tau[i], 1),
                "holding_torque_unit": "N" if not REVOLUTE[i] else "N*m",
                # key kept for compatibility; for the motor the value is a torque (N*m)
                "actuator_force_N": _r(F[i], 1),
                "actuator_force_unit": "N*m" if i in motor else "N",
            }
        )
    # the rear cylinders are actuators 0/1 for joints 0/1 jointly
    rows[0]["actuator_note"] = "rear-arm left/right cylinders drive q1 and q2 together"
    return rows


def _print_joints(console: Console, rows: list[dict[str, Any]]) -> None:
    t = Table(
        "joint", "value", "actuator", "length / angle", "holding load", "actuator force / torque"
    )
    for r in rows:
        t.add_row(
            r["joint"],
            f"{r['value']:.4f} {r['unit']}",
            r["actuator"],
            f"{r['actuator_value']:.4f} {r['actuator_unit']}",
            f"{r['holding_torque']:.0f} {r['holding_torque_unit']}",
            f"{r['actuator_force_N']:.0f} {r['actuator_force_unit']}",
        )
    console.print(t)


def _pose_dict(boom: Any, q: np.ndarray, travel: float) -> dict[str, Any]:
    from jumboctl.boom._kinematics import direction_angles, fk

    pose = fk(boom, q, travel)
    az, el = direction_angles(pose.direction)
    return {
        "collar_m": _r(pose.collar),
        "direction": _r(pose.direction, 8),
        "azimuth_deg": _r(math.degrees(az)),
        "elevation_deg": _r(math.degrees(el)),
        "bit_m": _r(pose.bit),
        "wrist_m": _r(pose.frames[3, :3, 3]),
        "height_above_floor_m": _r(pose.collar[2] + boom.pivot_height),
        "tool_frame": _r(pose.T),
        "travel_m": travel,
    }


@app.command(context_settings=_NUMERIC_ARGS)
def fk(
    q: QArgs,
    travel: TravelOpt = 0.0,
    parallel: Annotated[
        bool,
        typer.Option(
            "--parallel", help="Parallel holding: override q5, q6 so the feed is parallel to x."
        ),
    ] = False,
    boom_file: BoomOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Forward kinematics: collar point, feed direction, bit tip, cylinder lengths and loads."""
    from jumboctl.boom._ik import UnreachableError, hold_direction

    with _clean_errors():
        boom = _load(boom_file)
        qv = _check_q(boom, _q(q))
        if parallel:
            try:
                qv = hold_direction(boom, qv)
            except UnreachableError as exc:
                typer.echo(f"error: {exc}", err=True)
                raise typer.Exit(1) from None
        _check_q(boom, qv)
        _check_travel(boom, travel)
        out = _pose_dict(boom, qv, travel)
        out["joints"] = _joint_table(boom, qv)
    if as_json:
        typer.echo(_dump(out))
        return
    c = _console()
    c.print(f"collar point  {out['collar_m']} m (base frame)")
    c.print(
        f"direction     {out['direction']}  azimuth {out['azimuth_deg']:.3f} deg, "
        f"elevation {out['elevation_deg']:.3f} deg"
    )
    c.print(f"bit tip       {out['bit_m']} m (travel {travel:g} m)")
    c.print(f"height        {out['height_above_floor_m']:.3f} m above the floor")
    _print_joints(c, out["joints"])


@app.command(context_settings=_NUMERIC_ARGS)
def ik(
    collar: Annotated[
        tuple[float, float, float],
        typer.Option("--collar", help="Collar point X Y Z (m), boom base frame (or tunnel frame)."),
    ],
    direction: Annotated[
        tuple[float, float, float],
        typer.Option("--direction", help="Hole direction DX DY DZ (any length)."),
    ] = (1.0, 0.0, 0.0),
    feed_extension: Annotated[
        float | None,
        typer.Option(
            "--feed-extension",
            help="Preferred feed extension q7 (m; default: the joint's preferred value).",
        ),
    ] = None,
    rig_pose: Annotated[
        tuple[float, float, float, float, float, float] | None,
        typer.Option(
            "--rig-pose",
            help="Rig pose X Y Z (m) HEADING PITCH ROLL (deg) in the tunnel frame; the hole is "
            "then given in the tunnel frame (boom mounted at pivot height above the rig origin).",
        ),
    ] = None,
    boom_file: BoomOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Inverse kinematics for one hole; exits 1 with the reason if it is unreachable."""
    from jumboctl.boom._ik import UnreachableError, _unit
    from jumboctl.boom._ik import ik as solve

    def unit_direction(v: np.ndarray) -> np.ndarray:
        return _unit(v, "--direction")

    with _clean_errors():
        boom = _load(boom_file)
        _check_vector("--collar", collar, "3 finite numbers X Y Z (m)")
        _check_bounded("--collar", collar, MAX_COORD_M, "m")
        _check_vector("--direction", direction, "3 finite numbers DX DY DZ, not all 0")
        unit_direction(np.array(direction, dtype=float))  # a zero direction names the option
        if rig_pose is not None:
            _check_vector("--rig-pose", rig_pose, "6 finite numbers X Y Z (m) H P R (deg)")
            _check_bounded("--rig-pose X Y Z", rig_pose[:3], MAX_COORD_M, "m")
            _check_bounded("--rig-pose HEADING PITCH ROLL", rig_pose[3:], 360.0, "deg")
            if not abs(rig_pose[4]) < 90.0:  # in degrees here; the library reports radians
                from jumboctl.errors import ParameterError

                raise ParameterError("--rig-pose PITCH", rig_pose[4], "|pitch| < 90 deg")
        p = np.array(collar, dtype=float)
        u = np.array(direction, dtype=float)
        if rig_pose is not None:
            from jumboctl.boom._placement import BoomMount, RigPose, transform_holes, tunnel_to_base

            x, y, z, h, pt, rl = rig_pose
            pose = RigPose(x, y, z, math.radians(h), math.radians(pt), math.radians(rl))
            T = tunnel_to_base(pose, BoomMount.for_boom(boom))
            p, u = transform_holes(T, p, u)
        try:
            res = solve(boom, p, u, feed_extension=feed_extension)
        except UnreachableError as exc:
            if as_json:
                typer.echo(
                    _dump(
                        {
                            "reachable": False,
                            "reason": exc.reason,
                            "position_error_m": _r(exc.position_error),
                            "angle_error_deg": _r(math.degrees(exc.angle_error)),
                            "joints_at_limits": exc.joints_at_limits,
                        }
                    )
                )
            else:
                typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(1) from None
        from jumboctl.boom._model import q_to_edge

        out = {
            "reachable": True,
            "frame": "boom base (x forward, y left, z up from the boom pivot)",
            "target_collar_m": _r(p),
            "target_direction": _r(unit_direction(u), 8),
            "q": _r(q_to_edge(res.q)),
            "q_units": ["deg", "deg", "m", "deg", "deg", "deg", "m"],
            "position_error_m": float(res.position_error),
            "angle_error_deg": float(math.degrees(res.angle_error)),
            "iterations": res.iterations,
            "seeds": res.seeds,
            "joints": _joint_table(boom, res.q),
        }
    if as_json:
        typer.echo(_dump(out))
        return
    c = _console()
    c.print("q = " + " ".join(f"{v:.4f}" for v in out["q"]) + "  (deg deg m deg deg deg m)")
    c.print(
        f"residual {res.position_error * 1000:.4f} mm, {math.degrees(res.angle_error):.5f} deg; "
        f"{res.iterations} DLS iterations, {res.seeds} seed(s)"
    )
    _print_joints(c, out["joints"])


@app.command()
def coverage(
    standoff: Annotated[
        float, typer.Option("--standoff", help="Face distance ahead of the boom pivot (m).")
    ] = 7.5,
    width: Annotated[float, typer.Option("--width", help="Face width (m).")] = 10.0,
    height: Annotated[float, typer.Option("--height", help="Face height above floor (m).")] = 8.0,
    resolution: Annotated[float, typer.Option("--resolution", help="Grid step (m).")] = 0.1,
    lookout: Annotated[
        float, typer.Option("--lookout", help="Look-out angle, outward from the face centre (deg).")
    ] = 0.0,
    profile: Annotated[
        bool,
        typer.Option(
            "--profile/--no-profile",
            help="Overlay a horseshoe tunnel profile of the face size and report its coverage.",
        ),
    ] = True,
    plot: Annotated[Path | None, typer.Option("--plot", help="Write the face map PNG.")] = None,
    boom_file: BoomOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Reachable face area at a stand-off, parallel holes or with a look-out angle."""
    import time

    from jumboctl.boom._coverage import coverage as cover
    from jumboctl.boom._coverage import horseshoe_profile

    with _clean_errors():
        boom = _load(boom_file)
        from jumboctl.errors import ParameterError

        if not 0.0 <= lookout < 90.0:  # checked here in degrees (the library sees radians)
            raise ParameterError("--lookout", lookout, "0 <= lookout < 90 deg")
        for key, v in (("--standoff", standoff), ("--width", width), ("--height", height)):
            if not 0.0 < v <= MAX_FACE_M:
                raise ParameterError(key, v, f"0 < {key[2:]} <= {MAX_FACE_M:g} m")
        if plot is not None:
            check_output_target(plot)
        if all(math.isfinite(v) and v > 0 for v in (width, height, resolution)):
            n = (round(width / resolution) + 1) * (round(height / resolution) + 1)
            if n > MAX_GRID_POINTS:
                r_min = math.sqrt(width * height / MAX_GRID_POINTS)
                raise ParameterError(
                    "--resolution",
                    resolution,
                    f"a grid of at most {MAX_GRID_POINTS} points (this face: {n}); "
                    f"for {width:g} x {height:g} m use >= {r_min:.3g} m",
                )
        prof = horseshoe_profile(width, height) if profile else None
        t0 = time.perf_counter()
        cov = cover(
            boom,
            standoff,
            width=width,
            height=height,
            resolution=resolution,
            lookout=math.radians(lookout),
            profile=prof,
        )
        elapsed = time.perf_counter() - t0
        out = cov.summary()
        out["seconds"] = round(elapsed, 3)
        if plot is not None:
            from jumboctl.boom.draw import draw_coverage

            save_figure(draw_coverage(cov), plot, dpi=110)
            out["plot"] = str(plot)
    if as_json:
        typer.echo(_dump(out))
        return
    c = _console()
    e = out["extents_m"]
    c.print(
        f"stand-off {standoff:g} m, look-out {lookout:g} deg, grid {out['grid'][0]}x"
        f"{out['grid'][1]} at {resolution:g} m"
    )
    if out["reachable_points"]:
        span = (
            f"  (y {e['y_min']:.2f}..{e['y_max']:.2f} m, "
            f"height {e['h_min']:.2f}..{e['h_max']:.2f} m)"
        )
    else:
        span = "  (no point of the face is reachable)"
    c.print(
        f"reachable: {out['reachable_points']}/{out['points']} points = {out['area_m2']:.2f} m²"
        + span
    )
    if "profile_covered_fraction" in out:
        c.print(f"tunnel profile covered: {100 * out['profile_covered_fraction']:.1f} %")
    c.print(f"computed in {elapsed:.2f} s" + (f"; plot: {plot}" if plot else ""))


@app.command(context_settings=_NUMERIC_ARGS)
def draw(
    q: QArgs,
    output: Annotated[Path, typer.Option("--output", "-o", help="PNG file to write.")] = Path(
        "boom.png"
    ),
    travel: TravelOpt = 0.0,
    views: Annotated[
        str, typer.Option("--views", help="Comma-separated views: side, top, 3d.")
    ] = "side,top,3d",
    standoff: Annotated[
        float | None,
        typer.Option("--standoff", help="Draw the face plane at this x (m; default: no face)."),
    ] = None,
    boom_file: BoomOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Draw the boom in a configuration (side, top and 3D views) to a PNG."""
    from jumboctl.boom.draw import draw_boom
    from jumboctl.errors import ParameterError

    with _clean_errors():
        boom = _load(boom_file)
        qv = _check_q(boom, _q(q))
        _check_travel(boom, travel)
        if standoff is not None and not 0.0 < standoff <= MAX_FACE_M:
            raise ParameterError("--standoff", standoff, f"0 < standoff <= {MAX_FACE_M:g} m")
        vs = tuple(v.strip() for v in views.split(",") if v.strip())
        if not vs or any(v not in ("side", "top", "3d") for v in vs):
            raise ParameterError("--views", views, "comma-separated subset of side, top, 3d")
        check_output_target(output)
        fig = draw_boom(boom, qv, travel, views=vs, standoff=standoff)
        save_figure(fig, output, dpi=100)
        out = _pose_dict(boom, qv, travel)
        out["output"] = str(output)
    if as_json:
        typer.echo(_dump(out))  # the whole pose, as `boom fk --json` (without the joint table)
        return
    typer.echo(f"wrote {output}; collar point {out['collar_m']} m")


@app.command()
def urdf(
    output: Annotated[Path, typer.Option("--output", "-o", help="URDF file (.urdf, .xml).")],
    carrier: Annotated[
        str | None,
        typer.Option("--carrier", help="The whole carrier (a carrier data set name or TOML path)."),
    ] = None,
    name: Annotated[str, typer.Option("--name", help="Robot name and link prefix (one boom).")] = (
        "boom"
    ),
    drill_joint: Annotated[
        bool,
        typer.Option(
            "--drill-joint/--no-drill-joint",
            help="The drill travel as a prismatic joint (else the drill sits at the collar).",
        ),
    ] = True,
    boom_file: BoomOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Export the boom (or the whole carrier) as URDF with primitive geometry."""
    from jumboctl._io import atomic_write_text
    from jumboctl._outputs import check_suffix
    from jumboctl.boom import urdf as boom_urdf_mod

    with _clean_errors():
        check_suffix(output, "urdf", "--output")
        check_output_target(output)
        if carrier is not None:
            if boom_file is not None:
                from jumboctl.errors import ParameterError

                raise ParameterError("--boom", str(boom_file), "not with --carrier (its data set "
                                     "names each boom's model)")  # fmt: skip
            from jumboctl.rig import load_carrier

            cfg, _path = load_carrier(carrier)
            text = boom_urdf_mod.carrier_urdf(cfg, drill_joint=drill_joint)
            booms = [b.name for b in cfg.booms]
        else:
            from jumboctl.rig import load_rig

            boom = _load(boom_file)
            rig = load_rig()[0] if boom_file is None else None
            text = boom_urdf_mod.boom_urdf(boom, name, drill_joint=drill_joint, rig=rig)
            booms = [name]
        atomic_write_text(output, text)
        out = _urdf_summary(text)
        out.update(output=str(output), booms=booms, bytes=len(text.encode()))
    if as_json:
        typer.echo(_dump(out))
        return
    typer.echo(
        f"wrote {output}: {len(booms)} boom(s), {out['links']} links, {out['joints']} joints "
        f"({out['movable_joints']} movable), {out['mass_kg']:.1f} kg"
    )


def _urdf_summary(text: str) -> dict[str, Any]:
    """Counts and the total mass of a URDF document we wrote."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(text)
    joints = root.findall("joint")
    mass = sum(float(m.get("value", 0.0)) for m in root.iter("mass"))
    return {
        "robot": root.get("name"),
        "links": len(root.findall("link")),
        "joints": len(joints),
        "movable_joints": sum(j.get("type") != "fixed" for j in joints),
        "mass_kg": _r(mass, 3),
    }
