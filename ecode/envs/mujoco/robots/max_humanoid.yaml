# Humanoid-v5 with length and radius of thigh, shin, upper arm and lower arm on both sides
# as scale factors in [0.5, 1.5] (ECoDe paper, "MaxHumanoid", 16 parameters).
# A lower arm's length moves its hand (a sphere of the same body) with the arm's end.
name: max_humanoid
description: Humanoid-v5; length and radius of the 8 limb segments as scale factors.
env_id: Humanoid-v5
base_xml: humanoid.xml
root_body: torso
height_scaled:
  healthy_z_range: [1.0, 2.0]
parameters:
  - {name: right_thigh_length, kind: length_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [right_thigh1]}
  - {name: right_thigh_radius, kind: radius_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [right_thigh1]}
  - {name: right_shin_length, kind: length_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [right_shin1]}
  - {name: right_shin_radius, kind: radius_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [right_shin1]}
  - {name: right_upper_arm_length, kind: length_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [right_uarm1]}
  - {name: right_upper_arm_radius, kind: radius_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [right_uarm1]}
  - {name: right_lower_arm_length, kind: length_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [right_larm]}
  - {name: right_lower_arm_radius, kind: radius_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [right_larm]}
  - {name: left_thigh_length, kind: length_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [left_thigh1]}
  - {name: left_thigh_radius, kind: radius_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [left_thigh1]}
  - {name: left_shin_length, kind: length_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [left_shin1]}
  - {name: left_shin_radius, kind: radius_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [left_shin1]}
  - {name: left_upper_arm_length, kind: length_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [left_uarm1]}
  - {name: left_upper_arm_radius, kind: radius_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [left_uarm1]}
  - {name: left_lower_arm_length, kind: length_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [left_larm]}
  - {name: left_lower_arm_radius, kind: radius_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [left_larm]}
