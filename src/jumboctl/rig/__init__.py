"""The rig control system of seed Figure 6: a PLC-shaped control program on a simulated boom.

Program (the public API the HMI, the field bus and the drilling round build on)
------------------------------------------------------------------------------
RigProgram(cfg, memory=None, alarms=None)   the control program: supervise(t, inputs, outputs)
    commands -> Ack: reset, acknowledge, pump_start, pump_stop, set_operation('auto'|'manual'),
    move_joints(q, mode='sync'|'sequenced', travel=None), move_to_hole(collar, direction, ...),
    stop; status() -> JSON-able dict; moves: list of Move (summary())
Ack, Move                                   command acknowledgement; a coordinated move
Runtime(program, provider, compiled=True, record=True, trace_cycles=0, realtime=False)
    tick(), run(duration), run_until(pred, timeout), run_move(), start_up(), stall(duration)
IOProvider                                  what a provider offers: read_inputs, step, t
Recorder                                    per-tick signals (arrays())

Process image (the PLC's I/O map; the program's only window onto the machine)
----------------------------------------------------------------------------
IOMap, InputImage, OutputImage, build_iomap(cfg)   ai/di/ao/do channel arrays by name

Data set
--------
RigConfig, load_rig(name_or_path='default') -> (cfg, path)   rig TOML (boom, actuators, pump)
with_controller(cfg, 'fuzzy'|'pid')         every drive on one controller (comparisons)
CarrierConfig, load_carrier(name_or_path)   N booms (1-4) on one carrier: mounts, pump stations
                                            (shared or one per boom), body box, proximity zones
RigLayout, rig_layout(cfg)                  actuator order, hydraulic sets, s = s0 + ratio·x

Simulated rig (the default I/O provider)
----------------------------------------
SimulatedRig(cfg, q0=None, seed=0)          8 hydraulic actuators on one pump, loads from the
                                            pose, sensors in the loop; set_panel, inject_fault,
                                            inject_pump_fault, clear_faults, truth()

Several booms
-------------
CarrierRig(carrier, rig_pose, tunnel, seed) N booms on one carrier: a RigProgram + SimulatedRig
                                            per boom, shared pump stations, collision avoidance
                                            (speed override, BOOM_PROXIMITY), move_joints /
                                            move_to_hole checked and replanned (OMPL RRT-Connect)

Parts
-----
motion task        jumboctl.rig._motion: motion_cycle / motion_cycle_ref, MODE_*, FAULT_*
supervision scan   jumboctl.rig._program: supervision_scan / _ref, joint_status / _ref
pump controller    PumpController (flow-demand feedforward + PI on supply pressure)
alarm device       AlarmManager, ALARM_CATALOGUE, AlarmDef, AlarmHandle, AlarmState,
                   AlarmView, AlarmTransition, Priority (ANSI/ISA-18.2 life cycle, shelving)
status memory      StatusMemory (SQLite WAL writer), MemoryReader, SCHEMA_VERSION, TABLES
plots              jumboctl.rig.plots.plot_move (imports matplotlib)
"""

from jumboctl.rig._alarms import (
    ALARM_CATALOGUE,
    AlarmDef,
    AlarmHandle,
    AlarmManager,
    AlarmState,
    AlarmTransition,
    AlarmView,
    Priority,
)
from jumboctl.rig._carrier import CarrierBoom, CarrierConfig, load_carrier
from jumboctl.rig._carrier_rig import CarrierRig
from jumboctl.rig._config import RigConfig, load_rig, with_controller
from jumboctl.rig._image import InputImage, IOMap, OutputImage, build_iomap
from jumboctl.rig._layout import RigLayout, rig_layout
from jumboctl.rig._memory import SCHEMA_VERSION, TABLES, MemoryReader, StatusMemory
from jumboctl.rig._program import Ack, Move, RigProgram
from jumboctl.rig._pump import PumpController
from jumboctl.rig._runtime import IOProvider, Recorder, Runtime
from jumboctl.rig._simrig import SimulatedRig

__all__ = [
    "ALARM_CATALOGUE",
    "SCHEMA_VERSION",
    "TABLES",
    "Ack",
    "AlarmDef",
    "AlarmHandle",
    "AlarmManager",
    "AlarmState",
    "AlarmTransition",
    "AlarmView",
    "CarrierBoom",
    "CarrierConfig",
    "CarrierRig",
    "IOMap",
    "IOProvider",
    "InputImage",
    "MemoryReader",
    "Move",
    "OutputImage",
    "Priority",
    "PumpController",
    "Recorder",
    "RigConfig",
    "RigLayout",
    "RigProgram",
    "Runtime",
    "SimulatedRig",
    "StatusMemory",
    "build_iomap",
    "load_carrier",
    "load_rig",
    "rig_layout",
    "with_controller",
]
