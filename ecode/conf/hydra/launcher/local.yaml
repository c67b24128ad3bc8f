# Local parallel runs through Hydra's joblib launcher (pip install -e ".[launchers]"):
#   python -m ecode.train -m hydra/launcher=local seed=range(0,4)
# Each run uses env.nthread physics threads and one torch thread; env.nthread=auto gives every run all the cores,
# so set it for parallel runs: n_jobs * env.nthread <= cores is a good start.
defaults:
  - joblib
n_jobs: 2
