# HalfCheetah-v5 (the Coadaptation paper's env, Luck et al. 2020) with the lengths of its six leg
# segments as scale factors in [0.25, 4] (as hopper.yaml): back thigh, shin and foot, then front.
# half_cheetah.xml sets settotalmass="14": every design weighs 14 kg, its mass spread by the geometry.
name: half_cheetah
description: HalfCheetah-v5; back and front thigh, shin and foot lengths as scale factors.
env_id: HalfCheetah-v5
base_xml: half_cheetah.xml
root_body: torso
# half_cheetah.xml spawns the torso at z=0.7, its lowest point (the back foot) this high above the
# floor: every design spawns as high, so the default design is gymnasium's HalfCheetah-v5 exactly.
spawn_clearance: 0.07640553574160625
parameters:
  - {name: bthigh_length, kind: length_scale, low: 0.25, high: 4.0, default: 1.0, geoms: [bthigh]}
  - {name: bshin_length, kind: length_scale, low: 0.25, high: 4.0, default: 1.0, geoms: [bshin]}
  - {name: bfoot_length, kind: length_scale, low: 0.25, high: 4.0, default: 1.0, geoms: [bfoot]}
  - {name: fthigh_length, kind: length_scale, low: 0.25, high: 4.0, default: 1.0, geoms: [fthigh]}
  - {name: fshin_length, kind: length_scale, low: 0.25, high: 4.0, default: 1.0, geoms: [fshin]}
  - {name: ffoot_length, kind: length_scale, low: 0.25, high: 4.0, default: 1.0, geoms: [ffoot]}
