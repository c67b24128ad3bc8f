# Humanoid-v5 with thigh, shin and foot lengths of both legs as scale factors in [0.5, 1.5].
# The foot is a sphere: its "length" is its diameter (the radius is scaled).
name: humanoid
description: Humanoid-v5; thigh, shin and foot lengths (right, then left) as scale factors.
env_id: Humanoid-v5
base_xml: humanoid.xml
root_body: torso
height_scaled:
  healthy_z_range: [1.0, 2.0]
parameters:
  - {name: right_thigh_length, kind: length_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [right_thigh1]}
  - {name: right_shin_length, kind: length_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [right_shin1]}
  - {name: right_foot_length, kind: length_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [right_foot]}
  - {name: left_thigh_length, kind: length_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [left_thigh1]}
  - {name: left_shin_length, kind: length_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [left_shin1]}
  - {name: left_foot_length, kind: length_scale, low: 0.5, high: 1.5, default: 1.0, geoms: [left_foot]}
