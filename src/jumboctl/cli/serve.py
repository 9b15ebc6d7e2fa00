"""`jumboctl serve`: the operator HMI on the simulated rig (HTTP API, WebSocket, page).

Thin layer over jumboctl.hmi. Binds 127.0.0.1 by default; any other address needs a token
file (--tokens), or the command refuses to start. `--new-token NAME:ROLE --tokens FILE` adds a
holder to a token file (its SHA-256 only) and prints the token once.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from jumboctl.cli._common import clean_errors
from jumboctl.errors import ParameterError


def register(app: typer.Typer) -> None:
    """Add the top-level `serve` command."""
    app.command("serve")(serve_cmd)


def _add_token(spec: str, path: Path | None, as_json: bool) -> None:
    from jumboctl._io import atomic_write, read_text_capped
    from jumboctl.hmi import TokenStore, new_token, token_digest

    name, _, role = spec.partition(":")
    if role not in ("viewer", "operator"):
        raise ParameterError("--new-token", spec, "NAME:viewer or NAME:operator")
    if path is None:
        raise ParameterError("--tokens", None, "the token file to add the holder to")
    old = read_text_capped(path) if path.exists() else ""  # the input policy (jumboctl._io)
    tok = new_token()
    text = (old.rstrip("\n") + "\n\n" if old.strip() else "") + (
        f'[[token]]\nname = "{name}"\nrole = "{role}"\nsha256 = "{token_digest(tok)}"\n'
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
    host: Annotated[str, typer.Option("--host", help="Address to bind.")] = "127.0.0.1",
    port: Annotated[int, typer.Option("--port", help="TCP port (0: any free port).")] = 8750,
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
        typer.Option("--anonymous", help="Role without a token: auto | viewer | operator | none."),
    ] = "auto",
    allow_origin: Annotated[
        list[str] | None, typer.Option("--allow-origin", help="Extra browser origin (repeatable).")
    ] = None,
    allow_host: Annotated[
        list[str] | None, typer.Option("--allow-host", help="Extra Host name (repeatable).")
    ] = None,
    drill_time_scale: Annotated[
        float, typer.Option("--drill-time-scale", help="Shorten drilling in the round (0-1].")
    ] = 1.0,
    seed: Annotated[int, typer.Option("--seed", help="Noise seed.")] = 0,
    rt_priority: Annotated[
        int, typer.Option("--rt-priority", help="Rig thread under SCHED_FIFO at this priority.")
    ] = 0,
    bus: Annotated[
        str | None,
        typer.Option("--bus", help="virtual: the rig's I/O over CANopen nodes (jumboctl bus)."),
    ] = None,
    new_token: Annotated[
        str | None, typer.Option("--new-token", help="NAME:ROLE: add a token to --tokens, exit.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print machine-readable JSON.")] = False,
) -> None:
    """Serve the operator HMI: the simulated rig in real time, its API and its page."""
    with clean_errors():
        if new_token is not None:
            _add_token(new_token, tokens, as_json)
            return
        from jumboctl.hmi import HMIConfig, TokenStore, check_bind, serve

        store = TokenStore.from_file(tokens) if tokens is not None else None
        anon = None if anonymous == "none" else anonymous
        check_bind(host, store, anon, tuple(allow_host or ()))
        cfg = HMIConfig(
            host=host, port=port, speed=speed, rig=rig, controller=controller, plan=plan,
            db=str(db), seed=seed, anonymous=anon, allow_origins=tuple(allow_origin or ()),
            allow_hosts=tuple(allow_host or ()), drill_time_scale=drill_time_scale,
            rt_priority=rt_priority, bus=bus,
        )  # fmt: skip

        def ready(url: str) -> None:
            if as_json:
                print(json.dumps({"url": url, "speed": speed, "rig": rig, "db": str(db),
                                  "tokens": len(store) if store else 0}), flush=True)  # fmt: skip
            else:
                print(f"jumboctl HMI on {url} (rig {rig}, speed {speed:g}x, memory {db}); "
                      "Ctrl-C stops", file=sys.stderr, flush=True)  # fmt: skip

        serve(cfg, store, on_ready=ready)
