# Slurm through Hydra's submitit launcher (pip install -e ".[launchers]"):
#   python -m ecode.train -m hydra/launcher=slurm hydra.launcher.partition=<partition> \
#       env=hopper scheduler=random_search,hyperband,ecode seed=range(0,10)
# A job that Slurm kills or preempts resumes from its checkpoint when the same sweep runs again
# (same hydra.sweep.dir). hydra/launcher=submitit_local runs the same jobs locally.
defaults:
  - submitit_slurm
timeout_min: 600
cpus_per_task: 2
tasks_per_node: 1
mem_gb: 8
nodes: 1
partition: null
array_parallelism: 64
