# Ant-v5 with the 12 link extents (hip, upper, lower of each leg) in [0.1, 0.5].
# Design space: ecode/envs/mujoco/robots/ant.yaml.
name: ant
budget_steps: 2_840_000
final_policy: latest     # the best design's policy after its last trial: a trial scored on its noisy training episodes makes the best trial partly luck
backend: batched         # batched (native batched MuJoCo) | gymnasium (the reference: gymnasium v5 env objects), same numbers | warp (MuJoCo Warp on `device`, float32)
nthread: auto            # backend=batched: physics threads; auto: the cores this process may use (1 on a busy machine)
kwargs: {}
