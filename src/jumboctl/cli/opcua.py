"""`jumboctl opcua`: the rig as an OPC UA server (mine systems, SCADA, historians).

Thin layer over jumboctl.opcua. Offers Basic256Sha256 SignAndEncrypt only; the None policy
only with --insecure-loopback on a loopback host. Users: --tokens (the HMI's token file: user
name = holder name, password = token) and --user-cert NAME:ROLE:FILE; --anonymous allows
read-only anonymous sessions. --export-nodeset FILE writes the address space (NodeSet2 XML,
the rig's namespace) and exits.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from jumboctl.cli._common import AllocationOpt, CarrierOpt, DrillModelOpt, clean_errors
from jumboctl.errors import ParameterError

if TYPE_CHECKING:
    from jumboctl.hmi import HMIConfig
    from jumboctl.opcua import OpcUaConfig


def register(app: typer.Typer) -> None:
    """Add the top-level `opcua` command."""
    app.command("opcua")(opcua_cmd)


def _user_certs(specs: list[str]) -> list[tuple[str, str, Path]]:
    out = []
    for spec in specs:
        name, _, rest = spec.partition(":")
        role, _, path = rest.partition(":")
        if not name or role not in ("viewer", "operator") or not path:
            raise ParameterError("--user-cert", spec, "NAME:viewer|operator:CERTFILE")
        out.append((name, role, Path(path)))
    return out


def opcua_cmd(
    host: Annotated[str, typer.Option("--host", help="Address to bind.")] = "127.0.0.1",
    port: Annotated[int, typer.Option("--port", help="TCP port (1-65535).")] = 4840,
    speed: Annotated[float, typer.Option("--speed", help="Rig time per wall time (0.1-20).")] = 1.0,
    plan: Annotated[str | None, typer.Option("--plan", help="Plan file or 'example'.")] = "example",
    rig: Annotated[str, typer.Option("--rig", help="Rig data set (name or TOML).")] = "default",
    db: Annotated[Path, typer.Option("--db", help="Status memory (SQLite).")] = Path(
        "out/opcua/opcua.db"
    ),
    tokens: Annotated[
        Path | None, typer.Option("--tokens", help="The HMI's token file (user = holder name).")
    ] = None,
    user_cert: Annotated[
        list[str] | None,
        typer.Option("--user-cert", help="NAME:ROLE:FILE: an X.509 user certificate (repeat)."),
    ] = None,
    anonymous: Annotated[
        bool, typer.Option("--anonymous", help="Allow anonymous sessions (read-only).")
    ] = False,
    insecure_loopback: Annotated[
        bool, typer.Option("--insecure-loopback", help="Also offer the None policy (loopback).")
    ] = False,
    pki: Annotated[Path, typer.Option("--pki", help="Server certificate folder (0600).")] = Path(
        "out/opcua/pki"
    ),
    trust: Annotated[
        Path | None,
        typer.Option("--trust", help="Folder of the client certificates accepted (else any)."),
    ] = None,
    update_hz: Annotated[
        float, typer.Option("--update-hz", help="Status updates per second (1-50).")
    ] = 20.0,
    serial: Annotated[str, typer.Option("--serial", help="Machine serial number.")] = "SIM-0001",
    year: Annotated[int, typer.Option("--year", help="Year of construction.")] = 2026,
    drill_time_scale: Annotated[
        float,
        typer.Option("--drill-time-scale",
                     help="With --drill-model side: shorten drilling in the round (0-1]."),
    ] = 1.0,
    drill_model: DrillModelOpt = None,
    carrier: CarrierOpt = None,
    allocation: AllocationOpt = "ortools",
    rt_priority: Annotated[
        int, typer.Option("--rt-priority", help="Rig thread under SCHED_FIFO at this priority.")
    ] = 0,
    runtime_dir: Annotated[
        Path | None, typer.Option("--runtime", help="Attach to the runtime running in DIR.")
    ] = None,
    export_nodeset: Annotated[
        Path | None, typer.Option("--export-nodeset", help="Write NodeSet2 XML and exit.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print machine-readable JSON.")] = False,
) -> None:
    """Serve the simulated rig over OPC UA (OPC 40001-1 identification, A&C alarms)."""
    with clean_errors():
        from jumboctl.hmi import HMIConfig, TokenStore
        from jumboctl.hmi._auth import is_loopback
        from jumboctl.opcua import OpcUaConfig, load_user_certificates, serve_opcua

        store = TokenStore.from_file(tokens) if tokens is not None else None
        certs = load_user_certificates(_user_certs(user_cert or []))
        cfg = OpcUaConfig(
            host=host, port=port, pki=str(pki), anonymous=anonymous,
            insecure_loopback=insecure_loopback, update_hz=update_hz, serial_number=serial,
            year_of_construction=year, trust=None if trust is None else str(trust),
        )  # fmt: skip
        users = bool(store and len(store)) or bool(certs)
        if not is_loopback(host) and not users:
            raise ParameterError("--tokens", None, "a token file or --user-cert when binding a "
                                 "non-loopback address: every session must authenticate")
        if not users and not anonymous and export_nodeset is None:
            raise ParameterError("--tokens", None, "a token file, --user-cert or --anonymous: "
                                 "otherwise no session can log in")
        rcfg = HMIConfig(speed=speed, plan=plan, rig=rig, db=str(db),
                         drill_time_scale=drill_time_scale,
                         drill_model=drill_model or ("side" if carrier else "rig"),
                         rt_priority=rt_priority, carrier=carrier, allocation=allocation,
                         runtime_dir=None if runtime_dir is None else str(runtime_dir))  # fmt: skip
        if export_nodeset is not None:
            _export(rcfg, cfg, export_nodeset, as_json)
            return

        def ready(srv: object) -> None:
            if as_json:
                print(json.dumps({"endpoint": cfg.endpoint, "speed": speed, "rig": rig,
                                  "carrier": carrier,
                                  "policies": ["Basic256Sha256 SignAndEncrypt"]
                                  + (["None"] if insecure_loopback else []),
                                  "tokens": len(store) if store else 0,
                                  "user_certs": len(certs), "anonymous": anonymous,
                                  "pki": str(pki)}), flush=True)  # fmt: skip
            else:
                what = f"carrier {carrier}" if carrier else f"rig {rig}"
                print(f"jumboctl OPC UA server on {cfg.endpoint} ({what}, speed {speed:g}x, "
                      f"certificate in {pki}); Ctrl-C stops", file=sys.stderr, flush=True)

        serve_opcua(rcfg, cfg, store, certs, on_ready=ready)


def _export(rcfg: HMIConfig, cfg: OpcUaConfig, path: Path, as_json: bool) -> None:
    import asyncio

    from jumboctl.opcua import RIG_NS, RigOpcServer, make_service

    svc = make_service(rcfg)

    async def main() -> None:
        srv = RigOpcServer(svc, cfg)
        await srv.init()
        await srv.server.export_xml_by_ns(str(path), [RIG_NS])

    try:
        svc.start()  # the address space is built from the runtime's info (its actuators, booms)
        asyncio.run(main())
    finally:
        svc.stop()
    if as_json:
        print(json.dumps({"nodeset": str(path)}))
    else:
        print(f"NodeSet2 XML of {RIG_NS} written to {path}", file=sys.stderr)
