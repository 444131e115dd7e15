"""What a reaching task learns and where it reaches from: joint sets and effector frames, per robot."""

from __future__ import annotations

from ik.robot import Robot
from retarget.errors import OptionError

#: Effector names -> model frames, per robot (TALOS ``right_hand`` is the gripper's mounting link,
#: rigidly fixed to the last wrist link ``arm_right_7_link``; ``right_wrist`` is that link).
EFFECTORS: dict[str, dict[str, str]] = {
    "talos": {"right_hand": "gripper_right_base_link", "left_hand": "gripper_left_base_link",
              "right_wrist": "arm_right_7_link", "left_wrist": "arm_left_7_link"},
    "g1": {"right_hand": "right_rubber_hand", "left_hand": "left_rubber_hand",
           "right_wrist": "right_wrist_yaw_link", "left_wrist": "left_wrist_yaw_link"},
}

#: Joint-set names -> profile groups.
JOINT_SETS = {"upper-body": ("arms", "head", "torso"), "arms": ("arms",), "torso": ("torso",),
              "head": ("head",), "legs": ("legs",), "all": ("legs", "torso", "arms", "head", "other")}


def effector_frame(robot: Robot, name: str) -> str:
    """The model frame an effector name (``right_hand``...) or a frame name stands for."""
    frame = EFFECTORS.get(robot.name, {}).get(name, name)
    if not robot.model.existFrame(frame):
        known = ", ".join(EFFECTORS.get(robot.name, {}))
        raise OptionError(f"effector {name!r}: no frame {frame!r} in the {robot.name} model "
                          f"(use {known} or a frame name)")
    return frame


def select_joints(robot: Robot, spec: str) -> list[str]:
    """Joint names, in model order, of a joint set: ``upper-body``, ``arms``, group names joined by
    ``+`` (``arms+torso``), or a comma-separated list of joint names."""
    groups = robot.profile.groups
    chosen: set[str] = set()
    if "," in spec or spec in robot.joint_names:
        names = [n.strip() for n in spec.split(",") if n.strip()]
        bad = [n for n in names if n not in robot.joint_names]
        if bad:
            raise OptionError(f"joints {bad} are not actuated joints of {robot.name}")
        chosen = set(names)
    else:
        for part in spec.split("+"):
            part = part.strip()
            if part in JOINT_SETS:
                for g in JOINT_SETS[part]:
                    chosen |= set(groups.get(g, []))
            elif part in groups:
                chosen |= set(groups[part])
            else:
                options = sorted(set(JOINT_SETS) | set(groups))
                raise OptionError(f"unknown joint set {part!r} (use {', '.join(options)}, "
                                  "or joint names with commas)")
    names = [n for n in robot.joint_names if n in chosen]
    if not names:
        raise OptionError(f"joint set {spec!r} is empty for {robot.name}")
    return names


def effector_chain(robot: Robot, frame_id: int) -> list[str]:
    """Actuated joints between the root and the model frame ``frame_id``, root first."""
    model = robot.model
    joint = model.frames[frame_id].parentJoint
    chain = []
    while joint > 0:
        chain.append(model.names[joint])
        joint = model.parents[joint]
    return [n for n in reversed(chain) if n in robot.joint_names]
