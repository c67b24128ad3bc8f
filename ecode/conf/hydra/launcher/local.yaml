# Local parallel runs through Hydra's joblib launcher (pip install -e ".[launchers]"):
#   python -m ecode.train -m hydra/launcher=local seed=range(0,4)
# Each run uses env.nthread physics threads and one torch thread: n_jobs * nthread <= cores is a good start.
defaults:
  - joblib
n_jobs: 2
