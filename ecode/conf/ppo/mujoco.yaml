# PPO settings shared by the MuJoCo locomotion envs (continuous actions). The docs' performance page gives the
# measurements behind them.
defaults:
  - default
  - _self_
num_envs: 64                   # sub-envs per design (fewer for short trials, so that episodes can finish)
frames_per_batch: 2048
min_steps_per_env: null        # = the env's 1000-step episode limit
epochs: 10
minibatch_size: 256
lr: 3.0e-4
entropy_coeff: 0.0
normalize_observations: true   # running mean/std inside the UPN, saved with it
reward_scale: 0.1              # PPO learns from reward * 0.1; scores and returns stay in env units
distribution: normal           # a Gaussian; the collector clips its samples to the action box for the env
independent_scale: true        # its scale is learned, the same in every state
orthogonal_init: true          # orthogonal hidden weights: with the two above, the policy form of SB3's and CleanRL's PPO
compile: auto                  # torch.compile loss+backward+clip for the shared UPN, which compiles once per run
