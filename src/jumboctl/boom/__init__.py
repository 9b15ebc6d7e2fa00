"""Boom of the drill jumbo: model (data), kinematics, IK, cylinders, loads, placement, coverage.

SI inside (m, rad, N); degrees only at the edges. Joint vector q (7,): q1 boom swing, q2 boom
lift, q3 boom extension (m), q4 feed rotation, q5 feed tilt, q6 feed swing, q7 feed extension (m).

Model
    load_boom(path=None) -> Boom       validated boom TOML (default: mid-size single boom)
    Boom, BoomParams, JOINT_NAMES      spec + plain SI arrays for compiled code
    q_from_edge(v) / q_to_edge(q)      deg|m <-> rad|m joint vectors
Kinematics
    fk(boom, q, travel=0) -> Pose      collar point, feed direction, bit tip, all frames
    jacobian(boom, q) -> (6, 7)        geometric Jacobian of the collar point
    ik(boom, collar, direction, *, q0, feed_extension) -> IKResult
                                       analytic seed + DLS (limits, null space, restarts)
    UnreachableError                   ValueError: residuals, joints at their limits, reason
    analytic_seed(boom, collar, direction, q4, q7)
    hold_direction(boom, q, u)         parallel holding: wrist set so the feed points along u
    hold_path(boom, q_a, q_b, n, u)    a boom move in parallel-holding mode, (n, 7)
Actuators
    joints_to_actuators(boom, q) / actuators_to_joints(boom, s)   cylinder lengths <-> joints
    actuator_jacobian(boom, q)         moment arms ∂s/∂q;  actuator_forces(boom, q, tau)
    cosine_length / cosine_angle / cosine_arm   law-of-cosines cylinder
Loads
    gravity_torque(boom, q, travel, gravity) / gravity_torque_rne(...)   τ_g (two methods)
    holding_forces(boom, q, travel, gravity) -> (τ_hold, F_actuators)
    actuator_loads(boom, q, travel, gravity) -> (f_ext, m_eff)   per-actuator hydraulic load
    joint_inertia(boom, q, travel) -> M (7, 7)   point-mass joint-space inertia
Placement
    RigPose, BoomMount, tunnel_to_base, base_in_tunnel, transform_holes, gravity_in_base
Coverage
    coverage(boom, standoff, *, width, height, resolution, lookout) -> Coverage
    horseshoe_profile(width, height)
Geometry (module jumboctl.boom.geometry)
    CarrierGeometry(carrier, tunnel_profile, rig_pose)   capsules of links, feed, drill; carrier
                                       body box; tunnel profile; distances(qs) -> Proximity;
                                       path_clear(i, q_path, qs_others, stop_distance)
Drawings (module jumboctl.boom.draw; imports matplotlib)
    draw_boom, draw_side, draw_top, draw_3d, draw_coverage -> Figure
Compiled kernels (plain arrays in/out; callable from other @njit code)
    frames_nb, fk_nb, jacobian_nb, ik_nb, dls_nb, analytic_seed_nb, parallel_wrist_nb,
    joints_to_actuators_nb, actuators_to_joints_nb, actuators_to_joints_into,
    actuator_jacobian_nb, actuator_forces_nb,
    rear_lengths, rear_angles, gravity_torque_nb, actuator_loads_nb, coverage_nb;
    cylinder_params(boom) -> the actuator-geometry array they take
"""

from jumboctl.boom._coverage import Coverage, coverage, coverage_nb, horseshoe_profile
from jumboctl.boom._cylinders import (
    ACTUATOR_NAMES,
    actuator_forces,
    actuator_forces_nb,
    actuator_jacobian,
    actuator_jacobian_nb,
    actuator_ranges,
    actuators_to_joints,
    actuators_to_joints_into,
    actuators_to_joints_nb,
    cosine_angle,
    cosine_arm,
    cosine_length,
    cylinder_params,
    joints_to_actuators,
    joints_to_actuators_nb,
    rear_angles,
    rear_lengths,
)
from jumboctl.boom._ik import (
    IKResult,
    UnreachableError,
    analytic_seed,
    analytic_seed_nb,
    dls_nb,
    hold_direction,
    hold_path,
    ik,
    ik_nb,
    parallel_wrist_nb,
)
from jumboctl.boom._kinematics import Pose, fk, fk_nb, frames, frames_nb, jacobian, jacobian_nb
from jumboctl.boom._loads import (
    GRAVITY,
    actuator_loads,
    actuator_loads_nb,
    gravity_torque,
    gravity_torque_nb,
    gravity_torque_rne,
    holding_forces,
    joint_inertia,
    potential_energy,
)
from jumboctl.boom._model import (
    JOINT_NAMES,
    Boom,
    BoomParams,
    load_boom,
    q_from_edge,
    q_to_edge,
)
from jumboctl.boom._placement import (
    BoomMount,
    RigPose,
    base_in_tunnel,
    gravity_in_base,
    transform_holes,
    tunnel_to_base,
)

__all__ = [
    "ACTUATOR_NAMES",
    "GRAVITY",
    "JOINT_NAMES",
    "Boom",
    "BoomMount",
    "BoomParams",
    "Coverage",
    "IKResult",
    "Pose",
    "RigPose",
    "UnreachableError",
    "actuator_forces",
    "actuator_forces_nb",
    "actuator_jacobian",
    "actuator_jacobian_nb",
    "actuator_loads",
    "actuator_loads_nb",
    "actuator_ranges",
    "actuators_to_joints",
    "actuators_to_joints_into",
    "actuators_to_joints_nb",
    "analytic_seed",
    "analytic_seed_nb",
    "base_in_tunnel",
    "cosine_angle",
    "cosine_arm",
    "cosine_length",
    "coverage",
    "coverage_nb",
    "cylinder_params",
    "dls_nb",
    "fk",
    "fk_nb",
    "frames",
    "frames_nb",
    "gravity_in_base",
    "gravity_torque",
    "gravity_torque_nb",
    "gravity_torque_rne",
    "hold_direction",
    "hold_path",
    "holding_forces",
    "horseshoe_profile",
    "ik",
    "ik_nb",
    "jacobian",
    "jacobian_nb",
    "joint_inertia",
    "joints_to_actuators",
    "joints_to_actuators_nb",
    "load_boom",
    "parallel_wrist_nb",
    "potential_energy",
    "q_from_edge",
    "q_to_edge",
    "rear_angles",
    "rear_lengths",
    "transform_holes",
    "tunnel_to_base",
]
