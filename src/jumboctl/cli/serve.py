"""`jumboctl serve`: the operator HMI on the simulated rig (HTTP API, WebSocket, page).

Thin layer over jumboctl.hmi. The control runtime runs in a process of its own, started here
(or attached to with --runtime DIR: a `jumboctl runtime run` already running); the server is
its client. Binds 127.0.0.1 by default; any other address needs a token file (--tokens), or
the command refuses to start. A token is needed on loopback too: without --tokens the server
uses <db folder>/tokens.toml, and on first start creates it with one operator token, printing
once the address that opens the page with it (as Jupyter does). --cab makes anonymous
clients on loopback the cab's operator (a kiosk on the rig's own screen). `--new-token
NAME:ROLE[:STATION] --tokens FILE` adds a holder to a token file (its SHA-256 only) and prints
the token once.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from jumboctl.cli._common import AllocationOpt, CarrierOpt, DrillModelOpt, clean_errors
from jumboctl.errors import ParameterError


def register(app: typer.Typer) -> None:
    """Add the top-level `serve` command."""
    app.command("serve")(serve_cmd)


def _add_token(spec: str, path: Path | None, as_json: bool) -> None:
    from jumboctl._io import atomic_write, read_text_capped
    from jumboctl.hmi import TokenStore, new_token, token_digest

    name, _, rest = spec.partition(":")
    role, _, station = rest.partition(":")
    if role not in ("viewer", "operator"):
        raise ParameterError("--new-token", spec, "NAME:viewer or NAME:operator[:STATION]")
    if station and station not in ("cab", "remote", "office"):
        raise ParameterError("--new-token", spec, "STATION one of cab, remote, office")
    if path is None:
        raise ParameterError("--tokens", None, "the token file to add the holder to")
    old = read_text_capped(path) if path.exists() else ""  # the input policy (jumboctl._io)
    tok = new_token()
    st = f'station = "{station}"\n' if station else ""
    text = (old.rstrip("\n") + "\n\n" if old.strip() else "") + (
        f'[[token]]\nname = "{name}"\nrole = "{role}"\n{st}sha256 = "{token_digest(tok)}"\n'
    )
    atomic_write(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))
    try:
        TokenStore.from_file(path)  # the file as written must read back (names checked there)
    except Exception:
        atomic_write(path, lambda tmp: Path(tmp).write_text(old, encoding="utf-8"))
        raise
    if as_json:
        typer.echo(json.dumps({"name": name, "role": role, "token": tok, "file": str(path)}))
    else:
        typer.echo(f"token for {name} ({role}), shown once; only its SHA-256 is in {path}:")
        typer.echo(tok)


def serve_cmd(
    host: Annotated[
        str, typer.Option("--host", help="Address to bind (non-loopback: needs --tokens).")
    ] = "127.0.0.1",
    port: Annotated[int, typer.Option("--port", help="TCP port (0: any free port).")] = 8750,
    estop_port: Annotated[
        int | None,
        typer.Option("--estop-port", help="The e-stop's own port (default --port + 1; -1: off)."),
    ] = None,
    speed: Annotated[float, typer.Option("--speed", help="Rig time per wall time (0.1-20).")] = 1.0,
    plan: Annotated[str | None, typer.Option("--plan", help="Plan file or 'example'.")] = "example",
    rig: Annotated[str, typer.Option("--rig", help="Rig data set (name or TOML).")] = "default",
    controller: Annotated[
        str | None, typer.Option("--controller", help="fuzzy | pid (default: the data set's).")
    ] = None,
    db: Annotated[Path, typer.Option("--db", help="Status memory (SQLite).")] = Path(
        "out/hmi/hmi.db"
    ),
    tokens: Annotated[
        Path | None, typer.Option("--tokens", help="Token file (TOML: [[token]] name role sha256).")
    ] = None,
    anonymous: Annotated[
        str,
        typer.Option("--anonymous", help="Role without a token: none | viewer (--cab: operator)."),
    ] = "none",
    allow_origin: Annotated[
        list[str] | None, typer.Option("--allow-origin", help="Extra browser origin (repeatable).")
    ] = None,
    allow_host: Annotated[
        list[str] | None,
        typer.Option("--allow-host", help="Extra Host name, no wildcards (repeatable)."),
    ] = None,
    drill_time_scale: Annotated[
        float,
        typer.Option("--drill-time-scale",
                     help="With --drill-model side: shorten drilling in the round (0-1]."),
    ] = 1.0,
    drill_model: DrillModelOpt = None,
    carrier: CarrierOpt = None,
    allocation: AllocationOpt = "ortools",
    seed: Annotated[int, typer.Option("--seed", help="Noise seed.")] = 0,
    rt_priority: Annotated[
        int, typer.Option("--rt-priority", help="Rig thread under SCHED_FIFO at this priority.")
    ] = 0,
    bus: Annotated[
        str | None,
        typer.Option("--bus", help="virtual: the rig's I/O over CANopen nodes (jumboctl bus)."),
    ] = None,
    cab: Annotated[
        bool, typer.Option("--cab", help="A cab kiosk: anonymous loopback clients operate.")
    ] = False,
    runtime_dir: Annotated[
        Path | None, typer.Option("--runtime", help="Attach to the runtime running in DIR.")
    ] = None,
    cpu: Annotated[
        list[int] | None, typer.Option("--cpu", help="Pin the runtime to this CPU (repeatable).")
    ] = None,
    mlock: Annotated[bool, typer.Option("--mlock", help="Lock the runtime's memory.")] = False,
    tls_cert: Annotated[
        Path | None, typer.Option("--tls-cert", help="TLS certificate (PEM): serve https.")
    ] = None,
    tls_key: Annotated[
        Path | None, typer.Option("--tls-key", help="Its private key (PEM).")
    ] = None,
    new_token: Annotated[
        str | None,
        typer.Option("--new-token", help="NAME:ROLE[:STATION]: add a token to --tokens, exit."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print machine-readable JSON.")] = False,
) -> None:
    """Serve the operator HMI: the simulated rig in real time, its API and its page."""
    with clean_errors():
        if new_token is not None:
            _add_token(new_token, tokens, as_json)
            return
        from jumboctl.hmi import HMIConfig, TokenStore, check_bind, is_loopback, serve
        from jumboctl.hmi._auth import canonical_host, check_allow_hosts

        if (tls_cert is None) != (tls_key is None):
            raise ParameterError("--tls-key" if tls_key is None else "--tls-cert", None,
                                 "both --tls-cert and --tls-key, or neither")  # fmt: skip
        if cab and not is_loopback(host):
            raise ParameterError("--cab", host, "a loopback --host: the cab kiosk is the rig's "
                                 "own screen, never a network client")  # fmt: skip
        first_token: str | None = None
        made = False
        if tokens is None:  # the default file, made on a first start on loopback only
            tokens = db.parent / "tokens.toml"
            made = not tokens.exists() and not cab and is_loopback(host)
        store = TokenStore.from_file(tokens) if tokens.exists() else None
        if anonymous not in ("none", "auto", "viewer", "operator"):
            raise ParameterError("--anonymous", anonymous, "none | viewer")
        if anonymous == "operator" and not cab:
            raise ParameterError("--anonymous", anonymous, "none or viewer: a command needs a "
                                 "token, except from the cab kiosk (--cab)")  # fmt: skip
        anon = None if anonymous in ("none", "auto") else anonymous
        # every spelling of "every interface" ('', 0, ::0, [::]) is one: it needs --tokens
        # and --allow-host; a wildcard --allow-host ('*') is refused
        check_bind(host, store, anon, tuple(allow_host or ()))
        if made:
            first_token = _first_token(tokens)
            store = TokenStore.from_file(tokens)
        host = canonical_host(host)
        allow_host = list(check_allow_hosts(allow_host or ()))
        cfg = HMIConfig(
            host=host, port=port, speed=speed, rig=rig, controller=controller, plan=plan,
            db=str(db), seed=seed, anonymous=anon, allow_origins=tuple(allow_origin or ()),
            allow_hosts=tuple(allow_host or ()), drill_time_scale=drill_time_scale,
            drill_model=drill_model or ("side" if carrier else "rig"), rt_priority=rt_priority,
            bus=bus, cab=cab, carrier=carrier, allocation=allocation,
            cpus=tuple(cpu or ()), mlock=mlock,
            runtime_dir=None if runtime_dir is None else str(runtime_dir),
        )  # fmt: skip

        if estop_port is None:  # the HMI's port + 1; any free one beside a free HMI port
            estop_port = port + 1 if 0 < port < 65535 else 0
        if not -1 <= estop_port <= 65535 or (estop_port == port and port != 0):
            raise ParameterError("--estop-port", estop_port, "0..65535 other than --port "
                                 "(0: any free port), or -1 for none")  # fmt: skip
        estop_url: list[str] = []

        def ready(url: str) -> None:
            open_url = None if first_token is None else f"{url}#token={first_token}"
            e = estop_url[0] if estop_url else None
            if as_json:
                print(json.dumps({"url": url, "estop_url": e, "speed": speed, "rig": rig,
                                  "db": str(db), "tokens": len(store) if store else 0,
                                  "token_file": str(tokens), "open_url": open_url,
                                  "cab": cab, "carrier": carrier}), flush=True)  # fmt: skip
                return
            what = f"carrier {carrier}" if carrier else f"rig {rig}"
            print(f"jumboctl HMI on {url} ({what}, speed {speed:g}x, memory {db}); "
                  f"e-stop also at POST {e or '-'}; Ctrl-C stops", file=sys.stderr,
                  flush=True)  # fmt: skip
            if open_url is not None:
                print(f"first start: an operator token was made (only its SHA-256 is kept, in "
                      f"{tokens}). Open the page once with\n    {open_url}\n(the page keeps "
                      "the token for its tab; it is shown only now)", file=sys.stderr,
                      flush=True)  # fmt: skip

        serve(cfg, store, on_ready=ready, estop_port=None if estop_port == -1 else estop_port,
              on_estop=estop_url.append,
              tls=None if tls_cert is None else (str(tls_cert), str(tls_key)))  # fmt: skip


def _first_token(path: Path) -> str:
    """A token file with one operator token ('operator', station remote), mode 0600; the
    token, shown once."""
    import os

    from jumboctl.hmi import new_token, token_digest

    tok = new_token()
    path.parent.mkdir(parents=True, exist_ok=True)
    text = ("# jumboctl serve: made on first start; add holders with "
            "jumboctl serve --new-token NAME:ROLE[:STATION] --tokens FILE\n"
            '[[token]]\nname = "operator"\nrole = "operator"\n'
            f'sha256 = "{token_digest(tok)}"\n')  # fmt: skip
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        fh.write(text)
    return tok
