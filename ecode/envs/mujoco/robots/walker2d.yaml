# Walker2d-v5 with its 7 parts' lengths as scale factors in [0.8, 1.2] (ECoDe paper: +-20%).
name: walker2d
description: Walker2d-v5; torso, thigh, leg and foot lengths (right, then left) as scale factors.
env_id: Walker2d-v5
base_xml: walker2d_v5.xml
root_body: torso
height_scaled:
  healthy_z_range: [0.8, 2.0]
parameters:
  - {name: torso_length, kind: length_scale, low: 0.8, high: 1.2, default: 1.0, geoms: [torso_geom]}
  - {name: thigh_length, kind: length_scale, low: 0.8, high: 1.2, default: 1.0, geoms: [thigh_geom]}
  - {name: leg_length, kind: length_scale, low: 0.8, high: 1.2, default: 1.0, geoms: [leg_geom]}
  - {name: foot_length, kind: length_scale, low: 0.8, high: 1.2, default: 1.0, geoms: [foot_geom]}
  - {name: thigh_left_length, kind: length_scale, low: 0.8, high: 1.2, default: 1.0, geoms: [thigh_left_geom]}
  - {name: leg_left_length, kind: length_scale, low: 0.8, high: 1.2, default: 1.0, geoms: [leg_left_geom]}
  - {name: foot_left_length, kind: length_scale, low: 0.8, high: 1.2, default: 1.0, geoms: [foot_left_geom]}
