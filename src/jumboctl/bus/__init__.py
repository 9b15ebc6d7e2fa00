"""The communication module: CANopen (CiA 301) between the control program and the rig's nodes.

Built on python-can (interfaces: the in-process ``virtual`` bus by default; socketcan, pcan,
kvaser, ... by configuration) and canopen (object dictionaries, EDS, SDO, NMT, EMCY).

bus_profile(cfg, layout) -> [NodeSpec]   the rig's nodes and their PDOs (jumboctl.bus._profile)
object_dictionary(node, hb_ms), export_eds(node, hb_ms)   OD and EDS text (CiA 306) of a node
SimulatedNodes(cfg, sim=None, bus=None, clock='rig')   CiA 301 nodes in front of a SimulatedRig
BusMaster(cfg, nodes=None, bus=None, sync_period=0.01, ...)   the CiA 302-like master: an IOProvider
BusLink(master, program)              node loss / state fault / EMCY -> alarms and safe reactions
open_bus_rig(cfg, ...) -> (program, runtime, master)   everything wired (CLI, tests)
NodeProcess('sim' | 'eds')            nodes in a process of their own, over python-can-remote
decode_log(path, cfg, layout)         a candump-format bus log: named signals, NMT, SDO
"""

from jumboctl.bus._log import decode_log
from jumboctl.bus._master import BootUpError, BusLink, BusMaster, NodeStatus
from jumboctl.bus._nodes import EMCY_OVERCURRENT, EMCY_SENSOR, SimulatedNodes
from jumboctl.bus._profile import NodeSpec, Pdo, Signal, bus_profile, export_eds, object_dictionary
from jumboctl.bus._remote import NodeProcess
from jumboctl.bus._rig import open_bus_rig

__all__ = [
    "EMCY_OVERCURRENT",
    "EMCY_SENSOR",
    "BootUpError",
    "BusLink",
    "BusMaster",
    "NodeProcess",
    "NodeSpec",
    "NodeStatus",
    "Pdo",
    "Signal",
    "SimulatedNodes",
    "bus_profile",
    "decode_log",
    "export_eds",
    "object_dictionary",
    "open_bus_rig",
]
