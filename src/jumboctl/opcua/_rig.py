"""How the OPC UA server reaches the rig: one factory and one info helper.

The server is a client of the control runtime (jumboctl.runtime, a process of its own) and
uses only these members of the object `make_service` returns: ``snapshot`` / ``snapshot_data``
/ ``seq`` / ``running``, ``await aexecute(name, args, who, client)``, ``request_estop(reason)``,
``diagnostics()``, ``cfg``, and ``info()``. The object is `jumboctl.hmi.RigService`: it starts
a runtime process (or attaches to one, ``HMIConfig.runtime_dir``) and talks to it only through
the runtime's board and command socket.
"""

from __future__ import annotations

from typing import Any

from jumboctl.hmi._service import HMIConfig


def make_service(cfg: HMIConfig) -> Any:
    """The rig the server talks to (not started; the caller calls ``start()`` / ``stop()``)."""
    from jumboctl.hmi._service import RigService

    return RigService(cfg)


def rig_info(svc: Any) -> dict[str, Any]:
    """The rig's static description: name, version, description, actuators (name, group, unit,
    position range, valve command range, chamber pressure range), joints, supervision period,
    speed (the runtime's ``info()``, jumboctl.runtime.RuntimeHost.info)."""
    return dict(svc.info())
