"""Nodes in a process of their own, on a CAN bus shared over loopback (python-can-remote).

`NodeProcess` starts ``python -m jumboctl.bus._remote`` in a subprocess. That process serves a
python-can-remote bridge (WebSocket, 127.0.0.1, an ephemeral port) in front of a python-can
``virtual`` channel of its own, and puts a node set on that channel:

- ``kind='sim'``: `SimulatedNodes` on the wall clock (heartbeats, consumer and physics paced by
  the wall clock) in front of a SimulatedRig, as `open_bus_rig` would meet real devices;
- ``kind='eds'``: independent nodes: one ``canopen.LocalNode`` per node, built from the node's
  EDS file as `export_eds` writes it, with canopen's own NMT slave, SDO server and heartbeat
  producer (a wall-clock timer); the only glue is that an OPERATIONAL node transmits its TPDOs
  (mapped from the EDS) at each SYNC. Used to test the master against a stack we did not write.

Every client (the master, a log, a test's own tool) connects with python-can's ``remote``
interface: ``NodeProcess.bus`` gives the keyword arguments. The bridge passes each client's
frames to every other client, as a CAN bus does. Commands go to the process on its standard
input, one per line, each answered by ``ok`` or ``error ...``: ``kill NAME`` (silent from then
on), ``revive NAME`` (sim), ``nmt CMD NAME`` (eds: the node's own state change), ``boot NAME``
(eds: boot-up and PRE-OPERATIONAL), ``quit``.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from typing import IO, Any

_READY = "ready "


class NodeProcess:
    """The node process (module docstring). layout: bus_profile layout; heartbeat_ms: producer
    heartbeat time of every node; only: node names to serve (default all); boot: 'eds' nodes
    send their boot-up when the process starts (else they wait for ``boot``)."""

    def __init__(
        self,
        kind: str = "sim",
        *,
        layout: str = "devices",
        heartbeat_ms: int = 50,
        only: list[str] | None = None,
        boot: bool = True,
        timeout: float = 60.0,
    ) -> None:
        if kind not in ("sim", "eds"):
            from jumboctl.errors import ParameterError

            raise ParameterError("kind", kind, "sim | eds")
        args = [sys.executable, "-m", "jumboctl.bus._remote", kind, layout, str(heartbeat_ms),
                ",".join(only or []), "1" if boot else "0"]  # fmt: skip
        self.proc = subprocess.Popen(
            args, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1
        )
        line = self._readline(timeout)
        if not line.startswith(_READY):
            self.close()
            raise RuntimeError(f"node process did not start: {line!r}")
        self.port = int(line[len(_READY) :])
        self.url = f"ws://127.0.0.1:{self.port}/"

    @property
    def bus(self) -> dict[str, Any]:
        """python-can Bus keyword arguments of a client of this bus."""
        return {"interface": "remote", "channel": self.url}

    def _readline(self, timeout: float) -> str:
        out: list[str] = []
        assert self.proc.stdout is not None
        th = threading.Thread(target=lambda: out.append(self.proc.stdout.readline()), daemon=True)
        th.start()
        th.join(timeout)
        return out[0].strip() if out else "timeout"

    def command(self, line: str, timeout: float = 10.0) -> None:
        """Send one command (module docstring); RuntimeError unless it answers ``ok``."""
        assert self.proc.stdin is not None
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        ans = self._readline(timeout)
        if ans != "ok":
            raise RuntimeError(f"node process: {line!r}: {ans}")

    def close(self) -> None:
        """Quit the process (and kill it if it does not end within 5 s)."""
        if self.proc.poll() is None:
            try:
                assert self.proc.stdin is not None
                self.proc.stdin.write("quit\n")
                self.proc.stdin.flush()
                self.proc.wait(5.0)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait(5.0)
        for f in (self.proc.stdin, self.proc.stdout):
            if f is not None:
                f.close()

    def __enter__(self) -> NodeProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _EdsNodes:
    """canopen LocalNodes from our EDS files (module docstring, kind 'eds')."""

    def __init__(self, bus: dict[str, Any], specs: list[Any], hb_ms: int, boot: bool) -> None:
        import canopen

        from jumboctl.bus._profile import export_eds

        self.net = canopen.Network()
        self.net.connect(**bus)
        self.nodes: dict[str, Any] = {}
        self._dir = tempfile.TemporaryDirectory(prefix="jumboctl-eds-")
        for s in specs:
            path = Path(self._dir.name) / f"{s.name}.eds"
            path.write_text(export_eds(s, hb_ms))
            d = canopen.import_od(str(path), s.node_id)
            n = canopen.LocalNode(s.node_id, d)
            self.net.add_node(n)
            n.tpdo.read(from_od=True)
            self.nodes[s.name] = n
        self.dead: set[str] = set()
        self.net.subscribe(0x80, self._on_sync)
        if boot:
            for name in self.nodes:
                self.boot(name)

    def boot(self, name: str) -> None:
        n = self.nodes[name]
        n.nmt.send_command(0x81)  # canopen's slave: state INITIALISING, sends the boot-up
        n.nmt.send_command(0x80)  # PRE-OPERATIONAL: its heartbeat producer starts

    def _on_sync(self, can_id: int, data: bytearray, timestamp: float) -> None:
        for name, n in self.nodes.items():
            if n.nmt.state == "OPERATIONAL" and name not in self.dead:
                for m in n.tpdo.map.values():
                    if m.enabled and m.cob_id:
                        m.transmit()

    def command(self, words: list[str]) -> None:
        if words[0] == "boot":
            self.boot(words[1])
        elif words[0] == "nmt":
            self.nodes[words[2]].nmt.send_command(int(words[1], 0))
        elif words[0] == "kill":  # silent from now on: no heartbeat, PDO, SDO or NMT
            n = self.nodes[words[1]]
            n.nmt.stop_heartbeat()
            self.dead.add(words[1])
            self.net.unsubscribe(n.sdo.rx_cobid, n.sdo.on_request)
            self.net.unsubscribe(0, n.nmt.on_command)
        else:
            raise KeyError(words[0])

    def close(self) -> None:
        for n in self.nodes.values():
            n.nmt.stop_heartbeat()
        self.net.disconnect()
        self._dir.cleanup()


def _serve(argv: list[str], stdin: IO[str], stdout: IO[str]) -> None:
    """The node process's main (module docstring)."""
    import itertools
    import os

    from can_remote.server import RemoteServer

    from jumboctl.bus._profile import bus_profile
    from jumboctl.rig import load_rig

    kind, layout, hb_ms, only, boot = argv[0], argv[1], int(argv[2]), argv[3], argv[4] == "1"
    chan = f"jumboctl-remote-{os.getpid()}-{next(itertools.count())}"
    server = RemoteServer(host="127.0.0.1", port=0, channel=chan, bustype="virtual")
    threading.Thread(target=server.serve_forever, daemon=True).start()
    cfg = load_rig()[0]
    bus = {"interface": "virtual", "channel": chan}
    names = [s for s in only.split(",") if s]
    nodes: Any
    if kind == "sim":
        from jumboctl.bus._nodes import SimulatedNodes

        nodes = SimulatedNodes(cfg, bus=bus, heartbeat_period=hb_ms / 1000, layout=layout,
                               clock="wall")  # fmt: skip
        nodes.power_on()
    else:
        specs = [s for s in bus_profile(cfg, layout) if not names or s.name in names]
        nodes = _EdsNodes(bus, specs, hb_ms, boot)
    stdout.write(f"{_READY}{server.server_port}\n")
    stdout.flush()
    try:
        for line in stdin:
            words = line.split()
            if not words:
                continue
            if words[0] == "quit":
                break
            try:
                if kind == "sim" and words[0] == "kill":
                    nodes.kill(words[1])
                elif kind == "sim" and words[0] == "revive":
                    nodes.revive(words[1])
                elif kind == "eds":
                    nodes.command(words)
                else:
                    raise KeyError(words[0])
                stdout.write("ok\n")
            except (KeyError, IndexError, ValueError) as e:
                stdout.write(f"error {e}\n")
            stdout.flush()
    finally:
        nodes.close()
        server.shutdown()


if __name__ == "__main__":
    import logging

    logging.disable(logging.WARNING)  # the bridge logs every connection
    _serve(sys.argv[1:], sys.stdin, sys.stdout)
