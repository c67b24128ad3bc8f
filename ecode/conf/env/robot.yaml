# Your own MuJoCo robot, no Python: its MJCF file plus a design-space YAML naming the bodies and geoms each
# parameter scales (copy ecode/envs/mujoco/robots/hopper.yaml; its base_xml may be your XML, relative to it):
#   python -m ecode.train env=robot env.robot=path/to/my_robot.yaml [env.name=my_robot]
name: robot              # the env's name in run directories and summaries
robot: null              # the robot YAML (required)
budget_steps: 2_130_000
final_policy: latest     # the best design's policy after its last trial: a trial scored on its noisy training episodes makes the best trial partly luck
backend: batched         # batched | gymnasium | warp, as for the bundled robots
nthread: auto
kwargs: {}
