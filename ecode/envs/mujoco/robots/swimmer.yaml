# Swimmer-v5 with the lengths of its three links (torso, mid, back; 1 m each) as scale factors in
# [0.25, 4], the design of Transform2Act's swimmer without its topology changes.
# base_xml is swimmer.xml beside this file: gymnasium's model with named link geoms (see its header).
name: swimmer
description: Swimmer-v5; the three link lengths (front to back) as scale factors.
env_id: Swimmer-v5
base_xml: swimmer.xml
root_body: torso
parameters:
  - {name: torso_length, kind: length_scale, low: 0.25, high: 4.0, default: 1.0, geoms: [torso_geom]}
  - {name: mid_length, kind: length_scale, low: 0.25, high: 4.0, default: 1.0, geoms: [mid_geom]}
  - {name: back_length, kind: length_scale, low: 0.25, high: 4.0, default: 1.0, geoms: [back_geom]}
