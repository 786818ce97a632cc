"""Topic and service names of DESIGN.md section 4-5 (defaults; all remappable)."""

from __future__ import annotations

CLOCK = "/clock"
JOINT_STATES = "/joint_states"
COMMANDS = "/effort_controller/commands"
JOINT_TRAJECTORY = "/ftc_controller/joint_trajectory"
REFERENCE = "/ftc_controller/reference"
ALPHA_HAT = "/ftc_controller/alpha_hat"
ACTUATOR_EFFECTIVENESS = "/fault_injector/actuator_effectiveness"
# Time-tagged fault events [t_effective_s, alpha1, alpha2]: lets the plant apply a scheduled
# fault at exactly the first step with t >= t_f whatever the delivery delay (README, Design).
FAULT_SCHEDULE = "/fault_injector/schedule"
INJECT_SERVICE = "/fault_injector/inject"
CLEAR_SERVICE = "/fault_injector/clear"

ROSOUT = "/rosout"
DIAGNOSTICS = "/diagnostics"  # diagnostic_msgs/DiagnosticArray from arm_plant and ftc_controller, 1 Hz
# ftc_controller logs this (then the end time) once it has answered the last step of the
# trajectory; ftc_arm run's watcher ends the run on it.
TRAJECTORY_ENDED = "trajectory ended at"

JOINT_NAMES = ("joint1", "joint2")

# What bag_recorder records by default, with message types.
RECORDED: dict[str, str] = {
    CLOCK: "rosgraph_msgs/msg/Clock",
    JOINT_STATES: "sensor_msgs/msg/JointState",
    COMMANDS: "std_msgs/msg/Float64MultiArray",
    JOINT_TRAJECTORY: "trajectory_msgs/msg/JointTrajectory",
    REFERENCE: "sensor_msgs/msg/JointState",
    ALPHA_HAT: "std_msgs/msg/Float64MultiArray",
    ACTUATOR_EFFECTIVENESS: "std_msgs/msg/Float64MultiArray",
    FAULT_SCHEDULE: "std_msgs/msg/Float64MultiArray",
}
