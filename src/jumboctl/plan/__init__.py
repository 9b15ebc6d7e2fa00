"""Drill plans (seed Figure 7): the plan model, IREDES / CSV / JSON files, design, sequencing.

Model
    DrillPlan, Hole, HoleType, HOLE_TYPES    holes in the tunnel (face) frame, SI
    TunnelProfile, SHAPES                    horseshoe | d-shape | arch-wall (width, height, R)
    validate_plan(plan) -> [Finding]         collars inside the profile, overlaps, depth
Files
    load_plan(path) / save_plan(plan, path)  by suffix: .xml (IREDES DRPPlan), .json, .csv
    read_iredes(path), iredes_bytes(plan), iredes_from_bytes(data)   safe IREDES reader/writer
    read_json_plan, read_csv_plan, plan_json_text, plan_csv_text, plan_from_dict
Design
    design_plan(profile, round_length, rules) -> DesignResult (plan, numbers, rationale)
    DesignRules, example_plan(), langefors_burden, relief_equivalent_diameter
Sequencing
    MotionLimits (from_rig), plan_targets(plan, boom, pose) -> Targets (IK per hole)
    travel_time_matrix(targets, limits), sequence(targets, limits, method=...) -> Sequence
    METHODS: 'lkh' (LKH-3 via elkai), 'nearest', 'rows', 'plan'
Several booms (jumboctl.plan._allocation; OR-Tools routing)
    allocate_holes(plan, carrier, rig_pose) -> Allocation   who drills which hole, in order
    split_holes(plan, carrier, rig_pose)     the simple split (left/right strips) for comparison
    drill_estimate(hole), carrier_separation(carrier)       service time, face keep-apart (opt.)
Laser positioning
    LaserSetup, LaserReading, laser_measure(pose, point, direction, setup, rng),
    estimate_pose(reading, point, direction) -> RigPose   rig pose from the reference line
Round (on jumboctl.rig; imports the rig layer on first use)
    run_round(plan, RoundSettings, db) -> RoundResult; resume_round(db)   jumboctl.plan._round
    RoundRunner(plan, settings, program=, runtime=, sim=, memory=, operator=, drill_in_rig_time=)
        the round as a tick-driven state machine on a rig someone else owns (_runner):
        prepare(), start(), on_tick(), pause/resume/abort/skip/select, status(), result()
    prepare_round(plan, settings, program, rng) -> PreparedRound   what prepare() computes,
        JSON-able (to_dict / from_dict): a worker process prepares, the runtime installs
    HoleLog, RoundResult                     the as-drilled record of a hole, of a round
    DrillParams, drill_hole, penetration_rate   coarse-step drilling model (jumboctl.plan._drilling)
    write_outputs(result, outdir)            report.md, PNGs, CSV, Parquet, quality log (_report)
    run_carrier_round(plan, carrier, settings, db) -> CarrierRoundResult   the round on N booms
        (CarrierRoundRunner on a jumboctl.rig.CarrierRig; _carrier_round); write_carrier_outputs
Measure while drilling (jumboctl.plan.mwd)
    MWD_FIELDS, UNITS, PHASES, MwdRecorder(hole_id, rate_hz) -> HoleMwd   the per-hole log
    write_mwd_parquet / read_mwd_parquet     one Parquet file per hole, units in the metadata
    write_mwd_iredes / read_mwd_iredes       IREDES-style DRMWD log of a round, safe reader
"""

from jumboctl.plan._design import (
    DesignResult,
    DesignRules,
    design_plan,
    example_plan,
    langefors_burden,
    relief_equivalent_diameter,
)
from jumboctl.plan._forms import (
    load_plan,
    plan_csv_text,
    plan_from_dict,
    plan_json_text,
    read_csv_plan,
    read_json_plan,
    save_plan,
)
from jumboctl.plan._iredes import iredes_bytes, iredes_from_bytes, read_iredes
from jumboctl.plan._model import HOLE_TYPES, DrillPlan, Finding, Hole, HoleType, validate_plan
from jumboctl.plan._profile import SHAPES, TunnelProfile

__all__ = [
    "HOLE_TYPES",
    "SHAPES",
    "DesignResult",
    "DesignRules",
    "DrillPlan",
    "Finding",
    "Hole",
    "HoleType",
    "TunnelProfile",
    "design_plan",
    "example_plan",
    "iredes_bytes",
    "iredes_from_bytes",
    "langefors_burden",
    "load_plan",
    "plan_csv_text",
    "plan_from_dict",
    "plan_json_text",
    "read_csv_plan",
    "read_iredes",
    "read_json_plan",
    "relief_equivalent_diameter",
    "save_plan",
    "validate_plan",
]
from jumboctl.plan._sequence import (
    METHODS,
    MotionLimits,
    Sequence,
    Targets,
    default_pose,
    move_time,
    plan_targets,
    sequence,
    travel_time_matrix,
)

__all__ += [
    "METHODS",
    "MotionLimits",
    "Sequence",
    "Targets",
    "default_pose",
    "move_time",
    "plan_targets",
    "sequence",
    "travel_time_matrix",
]

from jumboctl.plan._allocation import (  # noqa: E402
    Allocation,
    allocate_holes,
    carrier_separation,
    drill_estimate,
    split_holes,
)

__all__ += ["Allocation", "allocate_holes", "carrier_separation", "drill_estimate", "split_holes"]

from jumboctl.plan._positioning import LaserReading, LaserSetup, estimate_pose  # noqa: E402
from jumboctl.plan._positioning import measure as laser_measure  # noqa: E402

__all__ += ["LaserReading", "LaserSetup", "estimate_pose", "laser_measure"]

_LAZY = {
    "run_round": "jumboctl.plan._round",
    "resume_round": "jumboctl.plan._round",
    "RoundSettings": "jumboctl.plan._round",
    "RoundResult": "jumboctl.plan._round",
    "HoleLog": "jumboctl.plan._round",
    "RoundRunner": "jumboctl.plan._runner",
    "PreparedRound": "jumboctl.plan._runner",
    "prepare_round": "jumboctl.plan._runner",
    "DrillParams": "jumboctl.plan._drilling",
    "drill_hole": "jumboctl.plan._drilling",
    "penetration_rate": "jumboctl.plan._drilling",
    "write_outputs": "jumboctl.plan._report",
    "write_carrier_outputs": "jumboctl.plan._report",
    "run_carrier_round": "jumboctl.plan._carrier_round",
    "CarrierRoundRunner": "jumboctl.plan._carrier_round",
    "CarrierRoundResult": "jumboctl.plan._carrier_round",
    "face_step": "jumboctl.plan._allocation",
}
__all__ += list(_LAZY)


def __getattr__(name: str) -> object:
    """The round section (module docstring), imported on first use."""
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'jumboctl.plan' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(mod), name)
