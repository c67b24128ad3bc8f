# Humanoid-v5 with length and radius of thigh, shin, upper and lower arm on both sides (16), scale in [0.5, 1.5].
# Design space: ecode/envs/mujoco/robots/max_humanoid.yaml.
name: max_humanoid
budget_steps: 10_200_000
final_policy: latest     # the best design's policy after its last trial: a trial scored on its noisy training episodes makes the best trial partly luck
backend: batched         # batched (native batched MuJoCo) | gymnasium (the reference: gymnasium v5 env objects), same numbers | warp (MuJoCo Warp on `device`, float32)
nthread: auto            # backend=batched: physics threads; auto: the cores this process may use (1 on a busy machine)
kwargs: {}
