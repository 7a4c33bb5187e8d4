"""The LWR4+ arm, its tool and its world in Drake."""

from pa_drake.robot.plant import (
    ARM_URDF,
    HOME_FLANGE_POSITION,
    HOME_Q,
    JOINT_NAMES,
    LINK_NAMES,
    MODELS_DIR,
    NUM_JOINTS,
    POSITION_LIMITS,
    TOOL_LENGTH,
    TOOL_SDF,
    TORQUE_LIMITS,
    VELOCITY_LIMITS,
    ArmWorld,
    add_arm_world,
    home_tool_pose,
    set_default_home_pose,
    set_home_pose,
    tool_pose,
)

__all__ = [
    "ARM_URDF", "HOME_FLANGE_POSITION", "HOME_Q", "JOINT_NAMES", "LINK_NAMES", "MODELS_DIR",
    "NUM_JOINTS", "POSITION_LIMITS", "TOOL_LENGTH", "TOOL_SDF", "TORQUE_LIMITS",
    "VELOCITY_LIMITS", "ArmWorld", "add_arm_world", "home_tool_pose", "set_default_home_pose",
    "set_home_pose", "tool_pose",
]
