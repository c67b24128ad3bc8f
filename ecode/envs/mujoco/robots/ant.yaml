# Ant-v5 with the 12 link extents (hip, upper, lower link of each leg) in [0.1, 0.5].
# Every ant.xml link runs diagonally in the xy plane, fromto (0,0,0) -> (e, e, 0) up to signs:
# a link's "extent" is that e (its length is e * sqrt(2)). ant.xml has e = 0.2 (hip), 0.2 (upper)
# and 0.4 (lower), the defaults here, so the default design is ant.xml exactly.
# Legs are numbered as in ant.xml (hip_i/ankle_i joints): 1 front_left_leg (+x+y),
# 2 front_right_leg (-x+y), 3 back_leg (-x-y), 4 right_back_leg (+x-y).
name: ant
description: Ant-v5; hip, upper and lower link extents of the 4 legs.
env_id: Ant-v5
base_xml: ant.xml
root_body: torso
# spawn standing: the ankle angles of ant.xml's <custom> init_qpos (1 rad, inside the joint ranges)
init_qpos: {ankle_1: 1.0, ankle_2: -1.0, ankle_3: -1.0, ankle_4: 1.0}
height_scaled:
  healthy_z_range: [0.2, 1.0]
parameters:
  - {name: leg_1_hip, kind: length, low: 0.1, high: 0.5, default: 0.2, geoms: [aux_1_geom]}
  - {name: leg_1_upper, kind: length, low: 0.1, high: 0.5, default: 0.2, geoms: [left_leg_geom]}
  - {name: leg_1_lower, kind: length, low: 0.1, high: 0.5, default: 0.4, geoms: [left_ankle_geom]}
  - {name: leg_2_hip, kind: length, low: 0.1, high: 0.5, default: 0.2, geoms: [aux_2_geom]}
  - {name: leg_2_upper, kind: length, low: 0.1, high: 0.5, default: 0.2, geoms: [right_leg_geom]}
  - {name: leg_2_lower, kind: length, low: 0.1, high: 0.5, default: 0.4, geoms: [right_ankle_geom]}
  - {name: leg_3_hip, kind: length, low: 0.1, high: 0.5, default: 0.2, geoms: [aux_3_geom]}
  - {name: leg_3_upper, kind: length, low: 0.1, high: 0.5, default: 0.2, geoms: [back_leg_geom]}
  - {name: leg_3_lower, kind: length, low: 0.1, high: 0.5, default: 0.4, geoms: [third_ankle_geom]}
  - {name: leg_4_hip, kind: length, low: 0.1, high: 0.5, default: 0.2, geoms: [aux_4_geom]}
  - {name: leg_4_upper, kind: length, low: 0.1, high: 0.5, default: 0.2, geoms: [rightback_leg_geom]}
  - {name: leg_4_lower, kind: length, low: 0.1, high: 0.5, default: 0.4, geoms: [fourth_ankle_geom]}
