"""Running the real CLI (`python -m ecode.train`) from tests."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# A schedule of 12 resource units (M=3, eta=3) and 64-frame PPO batches: a whole search in seconds. Trials are
# scored on their training episodes, as a 500-step evaluation episode (CartPole's default score) would not fit.
TINY = [
    "scheduler.search.max_resource=3",
    "ppo.num_envs=2",
    "ppo.frames_per_batch=64",
    "ppo.min_steps_per_env=32",
    "ppo.minibatch_size=32",
    "ppo.epochs=1",
    "budget.total_steps=1600",
    "final_eval_episodes=2",
    "progress=false",
    "ppo.compile=false",
    "ppo.score=train",
]  # compiling is tested on its own (tests/upn/test_trainer.py)


def cli(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "ecode.train", *args], cwd=cwd, capture_output=True, text=True)
