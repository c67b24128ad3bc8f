# Hopper-v5 with designable leg (shin) and foot lengths (ECoDe paper: 1/4 to 4 times
# their original lengths). Copy this file to define another robot's design space.
name: hopper
description: Hopper-v5; leg_geom and foot_geom lengths as scale factors.
env_id: Hopper-v5             # gymnasium env class that simulates the robot
base_xml: hopper.xml          # gymnasium asset name, or a path relative to this file
root_body: torso              # moved vertically so the lowest point touches the floor
# gymnasium kwargs given for the default design, multiplied by
# (standing height of the design) / (standing height of the default design):
height_scaled:
  healthy_z_range: [0.7, .inf]
parameters:
  # kind: length_scale (multiplies a segment's length), length (absolute extent,
  # stretch = value / reference) or radius_scale (multiplies size[0]).
  # A segment keeps the end at its body's joint fixed; child bodies follow its other end.
  - {name: leg_length, kind: length_scale, low: 0.25, high: 4.0, default: 1.0, geoms: [leg_geom]}
  - {name: foot_length, kind: length_scale, low: 0.25, high: 4.0, default: 1.0, geoms: [foot_geom]}
