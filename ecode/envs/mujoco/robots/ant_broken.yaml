# Ant-v5 with the front-left leg's lower (ground-contact) link removed (ECoDe paper, "AntBroken"):
# the body of left_ankle_geom, its joint ankle_1 and that joint's actuator are deleted, so the
# robot has 7 actuators. The other 11 link extents are the design (see ant.yaml for "extent").
name: ant_broken
description: Ant-v5 without leg 1's lower link; the 11 remaining link extents.
env_id: Ant-v5
base_xml: ant.xml
root_body: torso
remove: [left_ankle_geom]
init_qpos: {ankle_2: -1.0, ankle_3: -1.0, ankle_4: 1.0}
height_scaled:
  healthy_z_range: [0.2, 1.0]
parameters:
  - {name: leg_1_hip, kind: length, low: 0.1, high: 0.5, default: 0.2, geoms: [aux_1_geom]}
  - {name: leg_1_upper, kind: length, low: 0.1, high: 0.5, default: 0.2, geoms: [left_leg_geom]}
  - {name: leg_2_hip, kind: length, low: 0.1, high: 0.5, default: 0.2, geoms: [aux_2_geom]}
  - {name: leg_2_upper, kind: length, low: 0.1, high: 0.5, default: 0.2, geoms: [right_leg_geom]}
  - {name: leg_2_lower, kind: length, low: 0.1, high: 0.5, default: 0.4, geoms: [right_ankle_geom]}
  - {name: leg_3_hip, kind: length, low: 0.1, high: 0.5, default: 0.2, geoms: [aux_3_geom]}
  - {name: leg_3_upper, kind: length, low: 0.1, high: 0.5, default: 0.2, geoms: [back_leg_geom]}
  - {name: leg_3_lower, kind: length, low: 0.1, high: 0.5, default: 0.4, geoms: [third_ankle_geom]}
  - {name: leg_4_hip, kind: length, low: 0.1, high: 0.5, default: 0.2, geoms: [aux_4_geom]}
  - {name: leg_4_upper, kind: length, low: 0.1, high: 0.5, default: 0.2, geoms: [rightback_leg_geom]}
  - {name: leg_4_lower, kind: length, low: 0.1, high: 0.5, default: 0.4, geoms: [fourth_ankle_geom]}
