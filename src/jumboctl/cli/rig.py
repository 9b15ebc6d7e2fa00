"""`jumboctl rig`: the rig control program on the simulated boom (info, move).

Thin layer over jumboctl.rig. Joint values on the command line: degrees for revolute joints,
metres for prismatic ones (as `jumboctl boom`); positions in metres in the boom base frame.
Exit status: 0 ok (the move finished, or the safety reaction to an injected fault or e-stop
happened), 1 the move did not finish without an injected cause, 2 bad argument or file.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from jumboctl._json import dump_json as _dump
from jumboctl.cli._common import check_seed, clean_errors
from jumboctl.errors import ParameterError

app = typer.Typer(
    name="rig",
    help="The rig control program on the simulated seven-joint boom: info, move.",
    no_args_is_help=True,
    add_completion=False,
)

_NUMERIC_ARGS = {"ignore_unknown_options": True, "allow_interspersed_args": True}
_FAULT = re.compile(r"^(?P<joint>[A-Za-z_.]+):(?P<kind>[a-z_]+)@(?P<t>[0-9.eE+-]+)$")
_KINDS = {"stuck": "stuck", "drift": "drift", "open_wire": "open_wire", "spike": "spikes",
          "spikes": "spikes"}  # fmt: skip
MAX_DURATION = 3600.0  # s of rig time one command may simulate

JsonOpt = Annotated[bool, typer.Option("--json", help="Print machine-readable JSON.")]
RigOpt = Annotated[
    Path | None, typer.Option("--rig", help="Rig data set TOML (default: the packaged rig).")
]


def _load(path: Path | None) -> Any:
    from jumboctl.rig import load_rig

    cfg, _p = load_rig(path if path is not None else "default")
    return cfg


def _r(v: Any, n: int = 6) -> Any:
    arr = np.round(np.asarray(v, dtype=float), n) + 0.0
    return arr.tolist() if arr.ndim else float(arr)


@app.command()
def info(rig: RigOpt = None, as_json: JsonOpt = False) -> None:
    """Joints, actuators (group, hydraulic set, stroke, gains), pump, sensors, I/O image."""
    from jumboctl.hydraulics import load_pump
    from jumboctl.rig import RigProgram

    with clean_errors():
        cfg = _load(rig)
        pg = RigProgram(cfg)
    lay = pg.layout
    acts = []
    for i, a in enumerate(cfg.actuators):
        p = lay.params[i]
        d = a.drive
        acts.append(
            {
                "name": a.name,
                "group": a.group,
                "hydraulics": a.hydraulics,
                "kind": "motor" if p.is_motor else "cylinder",
                "ratio": a.ratio,
                "stroke": float(lay.stroke[i]),
                "s0": float(lay.s0[i]),
                "x_soft_limits": [float(pg.x_min[i]), float(pg.x_max[i])],
                "controller": d.controller,
                "kp": d.kp,
                "ki": d.ki,
                "kd": d.kd,
                "kff": float(pg.mp[i, 4]),
                "deadband_V": float(pg.mp[i, 3]),
                "v_max": d.v_max,
                "a_max": d.a_max,
                "following_error": d.following_error,
                "position_sensor": a.position_sensor.get("sensor", "?"),
            }
        )
    pump = load_pump(cfg.pump.set)
    out = {
        "rig": cfg.name,
        "description": cfg.description,
        "timing_s": {
            "fast_period": cfg.timing.fast_period,
            "supervision_period": cfg.timing.supervision_period,
            "watchdog": cfg.timing.watchdog_factor * cfg.timing.supervision_period,
        },
        "joints": list(lay.boom.spec.joint_names) if hasattr(lay.boom.spec, "joint_names")
        else None,
        "actuators": acts,
        "encoders": [{"joint": e.joint, "disagreement_rad": e.disagreement} for e in cfg.encoders],
        "pump": {
            "set": cfg.pump.set,
            "displacement_m3_per_rev": pump.pump.displacement,
            "f_min_Hz": pump.inverter.f_min,
            "f_max_Hz": pump.inverter.f_max,
            "p_set_Pa": cfg.pump.control.p_set,
            "flow_budget_m3_s": pg.q_budget,
        },
        "io": pg.iomap.describe(),
        "units": "SI: m, rad (motor), s, Pa, V; actuator values in piston coordinates x",
    }  # fmt: skip
    if out["joints"] is None:
        from jumboctl.boom import JOINT_NAMES

        out["joints"] = list(JOINT_NAMES)
    if as_json:
        typer.echo(_dump(out, indent=2))
        return
    c = Console(width=max(Console().width, 120))
    c.print(f"[bold]{cfg.name}[/bold]: {cfg.description}")
    c.print(
        f"tasks: motion {cfg.timing.fast_period * 1e3:g} ms, supervision "
        f"{cfg.timing.supervision_period * 1e3:g} ms, "
        f"watchdog {out['timing_s']['watchdog'] * 1e3:g} ms"
    )
    tab = Table(title="actuators (piston coordinates: m, rad for the motor)")
    for col in ("name", "group", "set", "stroke", "soft limits", "ctrl", "kp", "ki", "kff",
                "v_max", "sensor"):  # fmt: skip
        tab.add_column(col)
    for a in acts:
        tab.add_row(
            a["name"], a["group"], a["hydraulics"], f"{a['stroke']:.3f}",
            f"{a['x_soft_limits'][0]:.3f}..{a['x_soft_limits'][1]:.3f}", a["controller"],
            f"{a['kp']:g}", f"{a['ki']:g}", f"{a['kff']:.1f}", f"{a['v_max']:g}",
            a["position_sensor"],
        )  # fmt: skip
    c.print(tab)
    c.print("encoders: " + ", ".join(f"{e.joint} (±{e.disagreement:g} rad)" for e in cfg.encoders))
    c.print(
        f"pump: {cfg.pump.set}, {pump.pump.displacement * 1e6:g} cm³/rev, "
        f"{pump.inverter.f_min:g}-{pump.inverter.f_max:g} Hz, p_set "
        f"{cfg.pump.control.p_set / 1e6:g} MPa, move flow budget {pg.q_budget * 6e4:.0f} L/min"
    )
    c.print(f"I/O image: {', '.join(f'{k} {len(v)}' for k, v in out['io'].items())} channels")


def _parse_faults(specs: list[str]) -> list[tuple[str, str, float]]:
    out = []
    for s in specs:
        m = _FAULT.match(s.strip())
        if m is None:
            raise ParameterError("--inject-fault", s, "JOINT:KIND@T, e.g. rear_left:stuck@3")
        kind = _KINDS.get(m.group("kind"))
        if kind is None:
            raise ParameterError("--inject-fault kind", m.group("kind"), " | ".join(sorted(_KINDS)))
        t = float(m.group("t"))
        if not (math.isfinite(t) and 0.0 <= t <= MAX_DURATION):
            raise ParameterError("--inject-fault time", t, f"0 <= T <= {MAX_DURATION:g} s")
        out.append((m.group("joint"), kind, t))
    return out


@app.command(context_settings=_NUMERIC_ARGS)
def move(
    to: Annotated[
        tuple[float, float, float, float, float, float, float] | None,
        typer.Option(
            "--to",
            help="Target joints Q1..Q7: q1 swing, q2 lift (deg), q3 extension (m), q4 rotation, "
            "q5 tilt, q6 swing (deg), q7 feed extension (m).",
        ),
    ] = None,
    collar: Annotated[
        tuple[float, float, float] | None,
        typer.Option("--collar", help="Hole collar point X Y Z (m, boom base frame): IK first."),
    ] = None,
    direction: Annotated[
        tuple[float, float, float],
        typer.Option("--direction", help="Hole direction DX DY DZ (with --collar)."),
    ] = (1.0, 0.0, 0.0),
    feed_extension: Annotated[
        float | None, typer.Option("--feed-extension", help="Preferred q7 for the IK (m).")
    ] = None,
    travel: Annotated[
        float | None, typer.Option("--travel", help="Drill travel target (m; default: keep).")
    ] = None,
    mode: Annotated[
        str, typer.Option("--mode", help="sync (all arrive together) | sequenced.")
    ] = "sync",
    inject_fault: Annotated[
        list[str] | None,
        typer.Option(
            "--inject-fault",
            help="JOINT:KIND@T (s after the move starts); KIND stuck|drift|open_wire|spike; "
            "JOINT an actuator or enc.<joint>. Repeatable.",
        ),
    ] = None,
    estop_at: Annotated[
        float | None, typer.Option("--estop-at", help="Press the e-stop T s after the move starts.")
    ] = None,
    db: Annotated[Path, typer.Option("--db", help="Operating-status memory (SQLite).")] = Path(
        "out/rig.db"
    ),
    plot: Annotated[Path | None, typer.Option("--plot", help="Write a PNG of the run.")] = None,
    csv_out: Annotated[
        Path | None, typer.Option("--csv", help="Write the trajectories (every tick, SI) as CSV.")
    ] = None,
    parquet_out: Annotated[
        Path | None, typer.Option("--parquet", help="Write the trajectories as Parquet.")
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="Sensor-noise seed.")] = 0,
    controller: Annotated[
        str | None,
        typer.Option("--controller", help="fuzzy | pid for every joint (default: the data set)."),
    ] = None,
    bus: Annotated[
        str | None,
        typer.Option("--bus", help="virtual: run over the CANopen bus (jumboctl bus)."),
    ] = None,
    rig: RigOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Start the rig, move the boom from its park pose to a target, report what happened."""
    from jumboctl.boom import q_from_edge
    from jumboctl.rig import AlarmManager, RigProgram, Runtime, SimulatedRig, StatusMemory

    with clean_errors():
        if (to is None) == (collar is None):
            raise ParameterError("--to / --collar", None, "exactly one of --to Q1..Q7 or --collar")
        if mode not in ("sync", "sequenced"):
            raise ParameterError("--mode", mode, "sync | sequenced")
        faults = _parse_faults(inject_fault or [])
        check_seed(seed)
        if estop_at is not None and not (math.isfinite(estop_at) and 0 <= estop_at <= MAX_DURATION):
            raise ParameterError("--estop-at", estop_at, f"0 <= T <= {MAX_DURATION:g} s")
        for name, vals in (("--collar", collar), ("--direction", direction), ("--to", to)):
            if vals is not None and not all(math.isfinite(v) and abs(v) < 1e6 for v in vals):
                raise ParameterError(name, list(vals), "finite numbers with |v| < 1e6")
        if travel is not None and not (math.isfinite(travel) and 0.0 <= travel <= 10.0):
            raise ParameterError("--travel", travel, "0 <= travel <= 10 m")
        from jumboctl._io import check_sqlite_file
        from jumboctl._outputs import check_outputs, ensure_parent

        check_outputs(
            {"--plot": plot, "--csv": csv_out, "--parquet": parquet_out, "--db": db},
            inputs=[rig] if rig is not None and Path(str(rig)).exists() else [],
            kinds={"--plot": "figure", "--csv": "csv", "--parquet": "parquet"},
        )
        if Path(db).exists():
            check_sqlite_file(db)
        cfg = _load(rig)
        if controller is not None:
            from jumboctl.rig import with_controller

            cfg = with_controller(cfg, controller)
        ensure_parent(db)
        memory = StatusMemory(
            db, rig=cfg.name, config={"command": "rig move", "mode": mode},
            snapshot_period=cfg.timing.snapshot_period,
        )  # fmt: skip
        sim = SimulatedRig(cfg, seed=seed)
        pg = RigProgram(cfg, memory=memory, alarms=AlarmManager())
        if bus not in (None, "virtual"):
            raise ParameterError("--bus", bus, "virtual (real buses: jumboctl bus run)")
        master = None
        if bus is None:
            rt = Runtime(pg, sim)
        else:
            from jumboctl.bus import open_bus_rig

            pg, rt, master = open_bus_rig(cfg, sim=sim, program=pg)
        for joint, _kind, _t in faults:  # validate the names before anything runs
            if not (joint in pg.names or joint.startswith("enc.")):
                raise ParameterError("--inject-fault joint", joint, " | ".join(pg.names))
        started = rt.start_up()
        if not started:
            memory.close()
            typer.echo(f"error: the rig did not start: {pg.state}, pump {pg.pump.reason}", err=True)
            raise typer.Exit(1)
        t_move = rt.t
        if to is not None:
            ack = pg.move_joints(q_from_edge(list(to)), mode=mode, travel=travel)
        else:
            ack = pg.move_to_hole(
                list(collar), list(direction), mode=mode,  # type: ignore[arg-type]
                feed_extension=feed_extension, travel=travel,
            )  # fmt: skip
        if not ack.accepted:
            memory.close()
            raise ParameterError("target", list(to or collar or ()), ack.reason)
        mv = pg.move
        assert mv is not None
        for joint, kind, t in faults:
            sim.inject_fault(joint, kind, t_move + t)
        t_estop = None if estop_at is None else t_move + estop_at
        t_end = mv.deadline + 1.0
        events: list[tuple[float, str]] = [(t_move, "move")]
        events += [(t_move + t, f"{j}:{k}") for j, k, t in faults]
        while rt.t < t_end:
            if t_estop is not None and rt.t >= t_estop - 1e-9 and sim.inputs.get("estop_ok") > 0:
                sim.set_panel(estop_ok=False)
                events.append((rt.t, "e-stop"))
            rt.tick()
            settled = pg.move is None and (t_estop is None or rt.t > t_estop + 0.2)
            if settled and (not faults or rt.t > t_move + max(t for _j, _k, t in faults) + 2.0):
                break
        rt.run(0.2)
        memory.commit()
        memory.close()
        if master is not None:
            master.close()
            master.nodes.close()  # type: ignore[union-attr]
    out = _report(pg, sim, rt, mv, t_move, faults, t_estop, db)
    if plot is not None:
        with clean_errors():
            from jumboctl._outputs import ensure_parent, save_figure
            from jumboctl.rig.plots import plot_move

            for a in out["alarms"]:
                events.append((a["t_active_s"], a["code"]))
            rec = rt.recorder.arrays() if rt.recorder else {}
            fig = plot_move(rec, pg.names, events, title=f"rig move ({mode}): {mv.state}")
            ensure_parent(plot)
            out["plot"] = str(save_figure(fig, plot))
    for target in (csv_out, parquet_out):
        if target is not None:
            with clean_errors():
                from jumboctl._outputs import ensure_parent
                from jumboctl.rig._runtime import write_trajectory

                ensure_parent(target)
                rec = rt.recorder.arrays() if rt.recorder else {}
                written = write_trajectory(target, rec, pg.names)
                out.setdefault("trajectories", []).append(str(written))
    if as_json:
        typer.echo(_dump(out, indent=2))
    else:
        _print_report(out)
    caused = bool(faults) or t_estop is not None
    if out["move"]["state"] != "done" and not caused:
        raise typer.Exit(1)


def _report(
    pg: Any, sim: Any, rt: Any, mv: Any, t_move: float, faults: list[tuple[str, str, float]],
    t_estop: float | None, db: Path,
) -> dict[str, Any]:  # fmt: skip
    from jumboctl.boom import fk, q_to_edge

    truth = sim.truth()
    pose_true = fk(pg.layout.boom, truth.q)
    summary = mv.summary()
    rec = rt.recorder.arrays() if rt.recorder else {}
    after = rec["t"] >= t_move if rec else None
    reactions = []
    for j, k, t in faults:
        t_f = t_move + t
        hit = [
            a for a in pg.alarms.alarms()
            if a.t_active is not None and a.t_active >= t_f - 1e-9
        ]  # fmt: skip
        first = min(hit, key=lambda a: a.t_active) if hit else None
        reactions.append(
            {
                "fault": f"{j}:{k}",
                "t_fault_s": t_f,
                "reaction": None if first is None else f"{first.code} {first.source}",
                "reaction_delay_s": None if first is None else first.t_active - t_f,
            }
        )
    if t_estop is not None:
        reactions.append(
            {"fault": "e-stop", "t_fault_s": t_estop, "state": pg.state,
             "reaction": "safe stop" if pg.state == "safe_stop" else None}
        )  # fmt: skip
    return {
        "move": summary,
        "t_move_start_s": t_move,
        "state": pg.state,
        "state_reason": pg.state_reason,
        "q_final_edge": _r(q_to_edge(truth.q)),
        "q_final": _r(truth.q),
        "collar_true_m": _r(pose_true.collar),
        "collar_error_true_m": float(np.linalg.norm(pose_true.collar - mv.collar_target)),
        "joints": pg.status()["joints"],
        "pump": pg.status()["pump"],
        "supply_min_Pa": float(rec["p_supply"][after].min()) if "p_supply" in rec else None,
        "valve_block_min_Pa": float(rec["p_block"][after].min()) if "p_block" in rec else None,
        "inverter_max_Hz": float(rec["f"][after].max()) if rec else None,
        "alarms": pg.status()["alarms"],
        "reactions": reactions,
        "db": str(db),
        "units": "SI (m, rad, s, Pa, V); q_final_edge in deg|m",
    }


def _print_report(out: dict[str, Any]) -> None:
    c = Console(width=max(Console().width, 110))
    m = out["move"]
    dur = m["duration_s"]
    c.print(
        f"move {m['move_id']} ({m['mode']}): [bold]{m['state']}[/bold]"
        + (f" ({m['reason']})" if m["reason"] else "")
        + (f" in {dur:.2f} s (planned {m['planned_s']:.2f} s)" if dur is not None else "")
    )
    if m["collar_error_m"] is not None:
        c.print(
            f"collar error {m['collar_error_m'] * 1e3:.1f} mm (measured), "
            f"{out['collar_error_true_m'] * 1e3:.1f} mm (true); direction "
            f"{math.degrees(m['direction_error_rad']):.2f} deg"
        )
    c.print(f"rig state: {out['state']} ({out['state_reason']})")
    c.print("final joints (deg|m): " + " ".join(f"{v:.3f}" for v in out["q_final_edge"]))
    c.print(
        f"supply: min {out['supply_min_Pa'] / 1e6:.1f} MPa at the pump, "
        f"{out['valve_block_min_Pa'] / 1e6:.1f} MPa at the valves; inverter up to "
        f"{out['inverter_max_Hz']:.1f} Hz"
    )
    tab = Table(title="joints")
    for col in ("actuator", "mode", "x", "target", "valve V", "fault"):
        tab.add_column(col)
    for j in out["joints"]:
        tab.add_row(
            j["name"], j["mode"], f"{j['x_m']:.4f}", f"{j['target_m']:.4f}",
            f"{j['valve_V']:.2f}", j["fault"],
        )  # fmt: skip
    c.print(tab)
    for r in out["reactions"]:
        if r["fault"] == "e-stop":
            c.print(f"e-stop at {r['t_fault_s']:.3f} s -> {r['reaction']}")
        else:
            delay = r["reaction_delay_s"]
            c.print(
                f"fault {r['fault']} at {r['t_fault_s']:.3f} s -> "
                + (f"{r['reaction']} after {delay:.3f} s" if delay is not None else "no reaction")
            )
    if out["alarms"]:
        tab = Table(title="alarms")
        for col in ("code", "source", "state", "priority", "t active (s)", "text"):
            tab.add_column(col)
        for a in out["alarms"]:
            tab.add_row(
                a["code"], a["source"], a["state"], a["priority"], f"{a['t_active_s']:.3f}",
                a["text"][:80],
            )  # fmt: skip
        c.print(tab)
    c.print(f"status memory: {out['db']}" + (f"; plot: {out['plot']}" if "plot" in out else ""))
