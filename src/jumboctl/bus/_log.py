"""Bus logs: python-can's candump-format writer (BusMaster(log_file=...)) and a decoder that
gives PDOs as named signals (of the layout's bus profile), heartbeats with the NMT state (a
boot-up as 'boot-up'), the master's heartbeat, EMCY codes, SYNC, NMT commands (name and target
node) and SDO transfers (CiA 301 command specifier: upload/download request or response with
index, sub-index and expedited data, or an abort with its code)."""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

from jumboctl._io import read_text_capped
from jumboctl.bus._profile import MASTER_ID, bus_profile
from jumboctl.errors import ConfigFormatError
from jumboctl.rig._config import RigConfig

_NMT = {0x01: "start", 0x02: "stop", 0x80: "enter pre-operational", 0x81: "reset node",
        0x82: "reset communication"}  # fmt: skip
_STATES = {0: "boot-up", 4: "STOPPED", 5: "OPERATIONAL", 127: "PRE-OPERATIONAL"}


def _sdo(data: bytes, server: bool) -> dict[str, Any]:
    """One SDO frame (CiA 301 7.2.4.3): what it is, index, sub-index, expedited value/abort."""
    if len(data) != 8:
        return {"error": f"SDO length {len(data)} != 8"}
    cs = data[0] >> 5
    idx, sub = struct.unpack_from("<HB", data, 1)
    out: dict[str, Any] = {"index": f"0x{idx:04X}", "subindex": sub}
    if cs == 4:
        out.update(sdo="abort", abort_code=f"0x{struct.unpack_from('<I', data, 4)[0]:08X}")
        return out
    names = ({2: "upload response", 3: "download response", 0: "segment upload response",
              1: "segment download response"} if server else
             {2: "upload request", 1: "download request", 3: "segment upload request",
              0: "segment download request"})  # fmt: skip
    out["sdo"] = names.get(cs, f"command {cs}")
    expedited = (data[0] >> 1) & 1
    if expedited and ((server and cs == 2) or (not server and cs == 1)):
        n = 4 - ((data[0] >> 2) & 3) if data[0] & 1 else 4
        out["value"] = int.from_bytes(data[4 : 4 + n], "little")
    return out


def decode_log(path: str | Path, cfg: RigConfig, layout: str = "devices") -> dict[str, Any]:
    """{'frames': [{t, cob_id, kind, node, signals | state | code | nmt | sdo ...}], 'unknown',
    'malformed'} from a candump log (`(ts) iface ID#DATA [R|T]` lines) with the PDOs of the
    ``layout`` (bus_profile); ConfigFormatError naming file and line if malformed."""
    p = Path(path)
    nodes = bus_profile(cfg, layout)
    text = read_text_capped(p)
    by_id = {n.node_id: n for n in nodes}
    pdo = {q.cob_id(n.node_id): (n, q) for n in nodes for q in n.pdos}
    frames: list[dict[str, Any]] = []
    unknown = malformed = 0
    for ln, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        try:
            parts = line.split()
            if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3] not in ("R", "T")):
                raise ValueError(line)
            ts, body = parts[0], parts[2]  # python-can adds R (received) / T (sent)
            t = float(ts.strip("()"))
            cid, data_hex = body.split("#", 1)
            cob = int(cid, 16)
            data = bytes.fromhex(data_hex)
        except ValueError:
            raise ConfigFormatError(
                str(p),
                ln,
                f"not a candump line (expected '(ts) iface ID#DATA [R|T]'): {line[:60]!r}",
            ) from None
        f: dict[str, Any] = {"t": t, "cob_id": f"0x{cob:03X}", "data": data.hex()}
        if cob in pdo:
            n, q = pdo[cob]
            f.update(kind=q.direction, node=n.name)
            try:
                f["signals"] = q.decode(data)
            except ValueError as e:
                f["error"] = str(e)
                malformed += 1
        elif cob == 0x080:
            f["kind"] = "sync"
        elif cob == 0x000:
            f["kind"] = "nmt"
            if len(data) == 2:
                tgt: Any = by_id[data[1]].name if data[1] in by_id else data[1]
                tgt = "all" if data[1] == 0 else tgt
                f.update(nmt=_NMT.get(data[0], f"command 0x{data[0]:02X}"), node=tgt)
            else:
                f["error"] = f"NMT length {len(data)} != 2"
                malformed += 1
        elif cob == 0x700 + MASTER_ID:
            f.update(kind="heartbeat", node="master",
                     state=_STATES.get(data[0] & 0x7F, data[0]) if data else None)  # fmt: skip
        elif 0x700 < cob <= 0x77F and cob - 0x700 in by_id:
            f.update(kind="heartbeat", node=by_id[cob - 0x700].name,
                     state=_STATES.get(data[0] & 0x7F, data[0]) if data else None)  # fmt: skip
            if len(data) != 1:
                f["error"] = f"heartbeat length {len(data)} != 1"
                malformed += 1
        elif 0x080 < cob <= 0x0FF and cob - 0x080 in by_id:
            f.update(kind="emcy", node=by_id[cob - 0x080].name)
            if len(data) >= 2:
                f["code"] = f"0x{struct.unpack_from('<H', data)[0]:04X}"
        elif (0x580 < cob <= 0x5FF or 0x600 < cob <= 0x67F) and (cob & 0x7F) in by_id:
            f.update(kind="sdo", node=by_id[cob & 0x7F].name)
            f.update(_sdo(data, cob < 0x600))
            if "error" in f:
                malformed += 1
        else:
            f["kind"] = "unknown"
            unknown += 1
        frames.append(f)
    return {"frames": frames, "unknown": unknown, "malformed": malformed}
