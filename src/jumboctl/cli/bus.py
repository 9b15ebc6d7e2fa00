"""`jumboctl bus`: the rig over CANopen (run, nodes, eds, log).

Thin layer over jumboctl.bus. Default bus: python-can's in-process ``virtual`` interface with
simulated nodes in front of the simulated rig; ``--interface socketcan --channel can0
--bitrate 1000000`` (or pcan, kvaser, remote, ... any python-can interface) talks to real nodes
instead (``--no-sim-nodes``; paced by the wall clock). The bit rate defaults to 1 Mbit/s: the
load figure is stated against it, and hardware interfaces are opened with it. Exit status: 0 ok,
1 the rig did not start or a move did not finish without an injected cause, 2 bad argument or
file.
"""

from __future__ import annotations

import contextlib
import math
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Any

import typer

from jumboctl._json import dump_json as _dump
from jumboctl._json import os_error_text as _os_error_text
from jumboctl.errors import JumboctlError, ParameterError

app = typer.Typer(
    name="bus",
    help="The rig over CANopen (python-can + canopen): run, nodes, eds, log.",
    no_args_is_help=True,
    add_completion=False,
)

_KILL = re.compile(r"^(?P<node>[A-Za-z0-9_.]+)@(?P<t>[0-9.eE+-]+)$")
MAX_DURATION = 3600.0

JsonOpt = Annotated[bool, typer.Option("--json", help="Print machine-readable JSON.")]
RigOpt = Annotated[
    Path | None, typer.Option("--rig", help="Rig data set TOML (default: the packaged rig).")
]
IfaceOpt = Annotated[
    str, typer.Option("--interface", help="python-can interface: virtual, socketcan, pcan, ...")
]
ChanOpt = Annotated[
    str | None, typer.Option("--channel", help="Channel (virtual: a name; socketcan: can0).")
]
BitrateOpt = Annotated[
    int | None,
    typer.Option("--bitrate", help="Bit rate in bit/s (default 1000000; hardware interfaces)."),
]
LayoutOpt = Annotated[
    str, typer.Option("--layout", help="devices (a node per device) | axis (fewer nodes).")
]
SimOpt = Annotated[
    bool | None,
    typer.Option("--sim-nodes/--no-sim-nodes", help="Simulated nodes (default: on virtual)."),
]


@contextlib.contextmanager
def _clean_errors() -> Iterator[None]:
    """Expected errors -> one stderr line and exit status 2."""
    from jumboctl.bus import BootUpError

    try:
        yield
    except OSError as exc:
        typer.echo(f"error: {_os_error_text(exc)}", err=True)
        raise typer.Exit(2) from None
    except BootUpError as exc:
        typer.echo(f"error: boot-up: {exc}", err=True)
        raise typer.Exit(1) from None
    except (JumboctlError, ValueError, KeyError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        typer.echo(f"error: {msg}", err=True)
        raise typer.Exit(2) from None


def _load(path: Path | None) -> Any:
    from jumboctl.rig import load_rig

    return load_rig("default" if path is None else path)[0]


def _bus_kw(interface: str, channel: str | None, bitrate: int | None) -> dict[str, Any]:
    import can

    if interface not in can.VALID_INTERFACES:
        allowed = " | ".join(sorted(can.VALID_INTERFACES))
        raise ParameterError("--interface", interface, allowed)
    kw: dict[str, Any] = {"interface": interface}
    kw["channel"] = (
        channel if channel is not None else ("jumboctl" if interface == "virtual" else None)
    )
    if kw["channel"] is None:
        raise ParameterError("--channel", None, "a channel name for this interface, e.g. can0")
    if bitrate is not None and not (10_000 <= bitrate <= 1_000_000):
        raise ParameterError("--bitrate", bitrate, "10000 <= bitrate <= 1000000 bit/s")
    if interface not in ("virtual", "remote"):  # the hardware's own bit rate
        from jumboctl.bus._profile import DEFAULT_BITRATE

        kw["bitrate"] = bitrate or DEFAULT_BITRATE
    return kw


def _layout(layout: str) -> str:
    from jumboctl.bus._profile import LAYOUTS

    if layout not in LAYOUTS:
        raise ParameterError("--layout", layout, " | ".join(LAYOUTS))
    return layout


def _parse_kills(specs: list[str], names: dict[str, str]) -> list[tuple[str, float]]:
    out = []
    for s in specs:
        m = _KILL.match(s.strip())
        if m is None:
            raise ParameterError("--kill-node", s, "NODE@T, NODE a name or node-ID, e.g. pump@2")
        node = m.group("node")
        node = names.get(node, node)
        if node not in names.values():
            allowed = " | ".join(dict.fromkeys(names.values()))
            raise ParameterError("--kill-node node", node, allowed)
        t = float(m.group("t"))
        if not (math.isfinite(t) and 0.0 <= t <= MAX_DURATION):
            raise ParameterError("--kill-node time", t, f"0 <= T <= {MAX_DURATION:g} s")
        out.append((node, t))
    return out


def _pct(x: list[float], q: float) -> float:
    import numpy as np

    return float(np.percentile(np.asarray(x), q)) if x else 0.0


@app.command()
def run(
    duration: Annotated[
        float, typer.Option("--duration", help="Rig time to run after start-up (s).")
    ] = 5.0,
    to: Annotated[
        tuple[float, float, float, float, float, float, float] | None,
        typer.Option("--to", help="Move to joints Q1..Q7 (deg for revolute, m for prismatic)."),
    ] = None,
    kill_node: Annotated[
        list[str] | None,
        typer.Option("--kill-node", help="NODE@T: node (name or ID) goes silent T s after start."),
    ] = None,
    sync_period: Annotated[
        float, typer.Option("--sync-period", help="SYNC period (s), a multiple of the fast period.")
    ] = 0.01,
    log: Annotated[Path | None, typer.Option("--log", help="Write a candump bus log.")] = None,
    layout: LayoutOpt = "devices",
    interface: IfaceOpt = "virtual",
    channel: ChanOpt = None,
    bitrate: BitrateOpt = None,
    sim_nodes: SimOpt = None,
    rig: RigOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Start the rig over the bus (boot-up checks, NMT start, pump), run, report."""
    import time

    from jumboctl.boom import q_from_edge
    from jumboctl.bus import bus_profile, open_bus_rig
    from jumboctl.bus._profile import DEFAULT_BITRATE, bus_load

    with _clean_errors():
        if not (math.isfinite(duration) and 0.0 <= duration <= MAX_DURATION):
            raise ParameterError("--duration", duration, f"0 <= T <= {MAX_DURATION:g} s")
        if to is not None and not all(math.isfinite(v) and abs(v) < 1e6 for v in to):
            raise ParameterError("--to", list(to), "finite numbers with |v| < 1e6")
        cfg = _load(rig)
        kw = _bus_kw(interface, channel, bitrate)
        layout = _layout(layout)
        names = {str(n.node_id): n.name for n in bus_profile(cfg, layout)}
        names.update({n: n for n in names.values()})
        kills = _parse_kills(kill_node or [], names)
        simulate = interface == "virtual" if sim_nodes is None else sim_nodes
        if log is not None:
            from jumboctl._outputs import check_output_target, ensure_parent

            check_output_target(log)
            ensure_parent(log)
        pg, rt, m = open_bus_rig(
            cfg, bus=kw, simulate_nodes=simulate, sync_period=sync_period, layout=layout,
            log_file=None if log is None else str(log),
        )  # fmt: skip
        try:
            w0 = time.perf_counter()
            started = rt.start_up()
            t0 = rt.t
            move = None
            if started and to is not None:
                ack = pg.move_joints(q_from_edge(list(to)))
                if not ack.accepted:
                    raise ParameterError("--to", list(to), ack.reason)
                move = pg.move
            pending = sorted(kills, key=lambda k: k[1])
            n = math.ceil(duration / pg.ts - 1e-9) if started else 0
            for _ in range(n):
                while pending and rt.t >= t0 + pending[0][1] - 1e-9:
                    if m.nodes is not None:
                        m.nodes.kill(pending.pop(0)[0])
                    else:
                        pending.pop(0)
                rt.tick()
            wall = time.perf_counter() - w0
            ex = [w * 1e3 for w in m.exchange_walls]
            rate = bitrate or DEFAULT_BITRATE
            out = {
                "started": started,
                "state": pg.state,
                "state_reason": pg.state_reason,
                "t_s": round(rt.t, 6),
                "wall_s": round(wall, 4),
                "bus": {
                    "interface": kw["interface"],
                    "channel": kw["channel"],
                    "sync_period_s": m.sync_period,
                    "syncs": m.syncs,
                    "sync_misses": m.sync_misses,
                    "frames_received": m.monitor.frames,
                    "unknown_cob_ids": m.monitor.unknown,
                    "bad_frames": m.bad_frames,
                    "exchange_ms_mean": round(sum(ex) / len(ex), 4) if ex else 0.0,
                    "exchange_ms_p99": round(_pct(ex, 99), 4),
                    "realtime": m.realtime,
                    "load_at_bitrate": round(
                        bus_load(m.specs, 1.0 / m.sync_period, rate, m.heartbeat_period), 4
                    ),
                    "bitrate": rate,
                },
                "joints": [
                    {"name": j["name"], "mode": j["mode"], "fault": j["fault"]}
                    for j in pg.status()["joints"]
                ],
                "move": None if move is None else move.summary(),
                "alarms": [
                    {"code": a.code, "source": a.source, "state": a.state.value}
                    for a in pg.alarms.alarms()
                ],
                "nodes": m.node_views(),
                "kills": [{"node": k, "t_s": t} for k, t in kills],
                "log": None if log is None else str(log),
            }
        finally:
            m.close()
            if m.nodes is not None:
                m.nodes.close()
    if as_json:
        typer.echo(_dump(out, indent=2))
    else:
        b = out["bus"]
        head = f"rig over the bus ({b['interface']}:{b['channel']}): {out['state']}"
        typer.echo(f"{head} ({out['state_reason']}) at t = {out['t_s']:.2f} s, "
                   f"wall {out['wall_s']:.2f} s")  # fmt: skip
        typer.echo(f"SYNC {1 / b['sync_period_s']:g} Hz: {b['syncs']} syncs, {b['sync_misses']} "
                   f"late, exchange {b['exchange_ms_mean']:.3f} ms mean / "
                   f"{b['exchange_ms_p99']:.3f} ms p99; {b['frames_received']} frames received, "
                   f"{b['unknown_cob_ids']} unknown COB-IDs, "
                   f"{b['bad_frames']} bad frames")  # fmt: skip
        typer.echo(f"cyclic traffic: {b['load_at_bitrate']:.0%} of {b['bitrate']} bit/s "
                   "(stuff bits excluded)")  # fmt: skip
        if out["move"] is not None:
            typer.echo(f"move: {out['move']['state']} {out['move']['reason']}")
        for a in out["alarms"]:
            typer.echo(f"alarm {a['code']} {a['source']}: {a['state']}")
        modes = ", ".join(f"{j['name']} {j['mode']}" for j in out["joints"])
        typer.echo(f"joints: {modes}")
        lost = [v["name"] for v in out["nodes"] if v["lost"]]
        typer.echo(f"nodes: {len(out['nodes'])}, lost: {', '.join(lost) or 'none'}")
    if not out["started"]:
        raise typer.Exit(1)
    if out["move"] is not None and out["move"]["state"] != "done" and not kills:
        raise typer.Exit(1)


@app.command()
def nodes(
    layout: LayoutOpt = "devices",
    interface: IfaceOpt = "virtual",
    channel: ChanOpt = None,
    bitrate: BitrateOpt = None,
    sim_nodes: SimOpt = None,
    rig: RigOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Boot the bus, run 0.5 s and list the nodes: ID, profile, NMT state, heartbeat age."""
    from jumboctl.bus import open_bus_rig

    with _clean_errors():
        cfg = _load(rig)
        kw = _bus_kw(interface, channel, bitrate)
        layout = _layout(layout)
        simulate = interface == "virtual" if sim_nodes is None else sim_nodes
        _pg, rt, m = open_bus_rig(cfg, bus=kw, simulate_nodes=simulate, record=False, layout=layout)
        try:
            rt.run(0.5)
            views = m.node_views()
        finally:
            m.close()
            if m.nodes is not None:
                m.nodes.close()
    if as_json:
        typer.echo(_dump({"nodes": views}, indent=2))
        return
    typer.echo(f"{'node':<22}{'id':>4}  {'CiA':>4}  {'state':<16}{'hb age s':>9}  emcy")
    for v in views:
        age = "-" if v["heartbeat_age"] is None else f"{v['heartbeat_age']:.3f}"
        typer.echo(f"{v['name']:<22}{v['node_id']:>4}  {v['profile']:>4}  {v['state']:<16}"
                   f"{age:>9}  {v['emcy']}")  # fmt: skip


@app.command()
def eds(
    output: Annotated[Path, typer.Option("--output", help="Directory for the EDS files.")],
    layout: LayoutOpt = "devices",
    rig: RigOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Write one EDS file (CiA 306) per node of the rig, named <node>.eds."""
    from jumboctl._io import atomic_write_text
    from jumboctl.bus import bus_profile, export_eds
    from jumboctl.bus._profile import HEARTBEAT_PERIOD

    with _clean_errors():
        layout = _layout(layout)
        cfg = _load(rig)
        if output.exists() and not output.is_dir():
            raise ParameterError("--output", str(output), "a directory")
        output.mkdir(parents=True, exist_ok=True)
        files = []
        for n in bus_profile(cfg, layout):
            p = output / f"{n.name}.eds"
            atomic_write_text(p, export_eds(n, round(HEARTBEAT_PERIOD * 1000)))
            files.append({"node": n.name, "node_id": n.node_id, "file": str(p)})
    if as_json:
        typer.echo(_dump({"files": files}, indent=2))
    else:
        typer.echo(f"{len(files)} EDS files ({layout} layout) in {output}")


@app.command("log")
def log_cmd(
    file: Annotated[Path, typer.Argument(help="A candump-format bus log.")],
    limit: Annotated[int, typer.Option("--limit", help="At most this many frames.")] = 200,
    layout: LayoutOpt = "devices",
    rig: RigOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Decode a bus log: PDOs as named signals (of --layout), heartbeats, EMCY, SYNC, NMT, SDO."""
    from jumboctl.bus import decode_log

    with _clean_errors():
        if limit < 0:
            raise ParameterError("--limit", limit, ">= 0")
        layout = _layout(layout)
        out = decode_log(file, _load(rig), layout)
    frames = out["frames"][:limit]
    if as_json:
        typer.echo(_dump({**out, "frames": frames}, indent=2))
        return
    for f in frames:
        what = f.get("signals") or f.get("code") or f.get("nmt") or f.get("state", "")
        if isinstance(what, dict):
            what = " ".join(f"{k}={v:g}" for k, v in what.items())
        if f["kind"] == "sdo" and "sdo" in f:
            what = f"{f['sdo']} {f['index']}.{f['subindex']}"
            what += f" abort {f['abort_code']}" if "abort_code" in f else ""
            what += f" = {f['value']}" if "value" in f else ""
        what = f.get("error", what)
        typer.echo(f"{f['t']:.6f} {f['cob_id']} {f['kind']:<9} {f.get('node', ''):<20} {what}")
    typer.echo(
        f"{len(out['frames'])} frames, {out['unknown']} unknown, {out['malformed']} malformed"
    )
