# PAL TALOS (reference robot). Model: example-robot-data talos_reduced.urdf, floating base.
name: talos
urdf: example-robot-data:talos_data/robots/talos_reduced.urdf

# Sole frames and sole rectangles, metres, in the sole frame (x forward, y left, z up, origin on the sole plane).
soles:
  left:  {frame: left_sole_link,  x: [-0.11, 0.10], y: [-0.069, 0.069]}
  right: {frame: right_sole_link, x: [-0.11, 0.10], y: [-0.069, 0.069]}

# Anatomical neutral: standing straight, arms hanging, palms to the thighs. Joint axes for the
# mapping are read from the model in this configuration. Unlisted joints: 0, except elbows and
# knees, which are set to where the limb is straight (landmarks collinear).
neutral: {}

# Standing configuration (TALOS half-sitting legs, arms down clear of the thighs). The base height is
# computed so that both soles lie flat on z = 0, centred on the world origin.
standing:
  leg_left_3_joint: -0.411354
  leg_left_4_joint: 0.859395
  leg_left_5_joint: -0.448041
  leg_right_3_joint: -0.411354
  leg_right_4_joint: 0.859395
  leg_right_5_joint: -0.448041
  arm_left_2_joint: 0.17
  arm_left_4_joint: -0.30
  arm_right_2_joint: -0.17
  arm_right_4_joint: -0.30

groups:
  legs: [leg_left_1_joint, leg_left_2_joint, leg_left_3_joint, leg_left_4_joint, leg_left_5_joint, leg_left_6_joint,
         leg_right_1_joint, leg_right_2_joint, leg_right_3_joint, leg_right_4_joint, leg_right_5_joint, leg_right_6_joint]
  torso: [torso_1_joint, torso_2_joint]
  arms: [arm_left_1_joint, arm_left_2_joint, arm_left_3_joint, arm_left_4_joint, arm_left_5_joint, arm_left_6_joint,
         arm_left_7_joint, arm_right_1_joint, arm_right_2_joint, arm_right_3_joint, arm_right_4_joint,
         arm_right_5_joint, arm_right_6_joint, arm_right_7_joint]
  head: [head_1_joint, head_2_joint]
  other: [gripper_left_joint, gripper_right_joint]

# Which human segment pair drives which joint chain (joints in chain order, parent to child).
# relative: the chain follows the human's motion relative to the calibration frame, added to the
# standing configuration (legs: the robot keeps its bent-knee stance); otherwise it copies the
# human's anatomical joint rotation.
chains:
  waist:          {parent: pelvis, child: chest, joints: [torso_1_joint, torso_2_joint]}
  neck:           {parent: chest, child: head, joints: [head_1_joint, head_2_joint]}
  left_shoulder:  {parent: chest, child: left_upper_arm, joints: [arm_left_1_joint, arm_left_2_joint, arm_left_3_joint]}
  left_elbow:     {parent: left_upper_arm, child: left_forearm, joints: [arm_left_4_joint]}
  left_wrist:     {parent: left_forearm, child: left_hand, joints: [arm_left_5_joint, arm_left_6_joint, arm_left_7_joint]}
  right_shoulder: {parent: chest, child: right_upper_arm, joints: [arm_right_1_joint, arm_right_2_joint, arm_right_3_joint]}
  right_elbow:    {parent: right_upper_arm, child: right_forearm, joints: [arm_right_4_joint]}
  right_wrist:    {parent: right_forearm, child: right_hand, joints: [arm_right_5_joint, arm_right_6_joint, arm_right_7_joint]}
  left_hip:       {parent: pelvis, child: left_thigh, joints: [leg_left_1_joint, leg_left_2_joint, leg_left_3_joint], relative: true}
  left_knee:      {parent: left_thigh, child: left_shank, joints: [leg_left_4_joint], relative: true}
  left_ankle:     {parent: left_shank, child: left_foot, joints: [leg_left_5_joint, leg_left_6_joint], relative: true}
  right_hip:      {parent: pelvis, child: right_thigh, joints: [leg_right_1_joint, leg_right_2_joint, leg_right_3_joint], relative: true}
  right_knee:     {parent: right_thigh, child: right_shank, joints: [leg_right_4_joint], relative: true}
  right_ankle:    {parent: right_shank, child: right_foot, joints: [leg_right_5_joint, leg_right_6_joint], relative: true}

# Robot joints whose origins stand for the human's anatomical joints (fidelity descriptors).
landmarks:
  left_trunk_shoulder: arm_left_1_joint     # torso-fixed: arm_1 (yaw) swings arm_2's origin
  right_trunk_shoulder: arm_right_1_joint
  left_shoulder: arm_left_2_joint
  left_elbow: arm_left_4_joint
  left_wrist: arm_left_6_joint
  right_shoulder: arm_right_2_joint
  right_elbow: arm_right_4_joint
  right_wrist: arm_right_6_joint
  left_hip: leg_left_1_joint
  left_knee: leg_left_4_joint
  left_ankle: leg_left_5_joint
  right_hip: leg_right_1_joint
  right_knee: leg_right_4_joint
  right_ankle: leg_right_5_joint

# Physics check (retarget simulate). talos_reduced.urdf gives the shoulder abduction joints
# (arm_*_2_joint) 22.3 N m, while PAL's own full model and the MuJoCo Menagerie TALOS give 100 N m;
# holding an arm out sideways takes about 85 N m, so the reduced file's figure cannot be the motor's.
# The simulation takes its joint torque limits from the full model (--effort-from overrides).
physics:
  effort_from: example-robot-data:talos_data/robots/talos_full_v2.urdf

# Balance options for this robot (ik.balance.BalanceOptions). twist_radius: the lever (m) with which the
# soles are first assumed to resist a twist (vertical moment) by their own friction; see BalanceOptions.
balance:
  twist_radius: 0.01
  cop_margin: 0.01
