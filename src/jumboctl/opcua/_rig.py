"""How the OPC UA server reaches the rig: one factory and one info helper.

The server is a client of the rig runtime and uses only these members of the object
`make_service` returns (the RuntimeClient contract of issue 19): ``snapshot`` / ``snapshot_data``
/ ``seq`` / ``running``, ``await aexecute(name, args, who, client)``, ``request_estop(reason)``,
``diagnostics()``, ``cfg``, and `rig_info` (``info()`` once the runtime process provides it).
Today the object is the in-process `jumboctl.hmi.RigService`; the runtime's `RuntimeClient`
replaces it here, in one line.
"""

from __future__ import annotations

from typing import Any

from jumboctl.hmi._service import HMIConfig


def make_service(cfg: HMIConfig) -> Any:
    """The rig the server talks to (not started; the caller calls ``start()`` / ``stop()``)."""
    from jumboctl.hmi._service import RigService

    return RigService(cfg)


def rig_info(svc: Any) -> dict[str, Any]:
    """The rig's static description: name, actuators (name, group, unit, position range,
    valve command range, chamber pressure range), joints, supervision period, speed.

    ``svc.info()`` when the service has it (the runtime process); otherwise computed from the
    in-process program as the HMI's GET /api/v1/info does, plus the valve and pressure ranges."""
    info = getattr(svc, "info", None)
    if callable(info):
        return dict(info())
    from jumboctl import __version__
    from jumboctl.boom import JOINT_NAMES

    pg = svc.program
    acts = []
    for a, p, lo, hi in zip(pg.cfg.actuators, pg.layout.params, pg.x_min, pg.x_max, strict=True):
        ps = a.pressure_sensor or {}
        acts.append({
            "name": a.name, "group": a.group, "unit": "rad" if p.is_motor else "m",
            "x_min_m": float(lo), "x_max_m": float(hi), "u_max_V": float(a.drive.u_max),
            "p_min_Pa": float(ps.get("range_min", 0.0)),
            "p_max_Pa": float(ps.get("range_max", 40e6)),
        })  # fmt: skip
    return {
        "version": __version__, "rig": pg.cfg.name, "description": pg.cfg.description,
        "actuators": acts, "joints": list(JOINT_NAMES), "speed": svc.cfg.speed,
        "supervision_period_s": pg.ts, "deadman_s": svc.cfg.deadman,
    }  # fmt: skip
