"""Running the CLI (`python -m ecode.train`) from tests.

``cli`` runs the CLI's own entry point, :func:`ecode.train.main`, in the test's process: the same code as
``python -m ecode.train`` from the argument checks to the exit status, without a new interpreter importing
torch for every run. ``cli_process`` runs the real command in a subprocess, for what only a process shows
(the module entry point, its exit status and output as a shell sees them, kills).
"""

import contextlib
import io
import os
import subprocess
import sys
import warnings
from pathlib import Path

import torch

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


def _show_warnings_as_a_process_does() -> None:
    """The interpreter's default warning filters, with warnings printed to stderr (pytest records them)."""
    warnings.resetwarnings()
    warnings.filterwarnings("default", category=DeprecationWarning, module="__main__")
    for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning):
        warnings.filterwarnings("ignore", category=category)
    warnings.simplefilter("default", append=True)

    def show(message, category, filename, lineno, file=None, line=None):
        sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))

    warnings.showwarning = show


@contextlib.contextmanager
def working_directory(path):
    """``contextlib.chdir`` of Python 3.11, for the 3.10 that ecode supports."""
    previous = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(previous)


def cli(*args, cwd=ROOT) -> subprocess.CompletedProcess:
    """``python -m ecode.train *args`` from ``cwd``, run in this process; its exit status and output."""
    from ecode.train import main

    out, err = io.StringIO(), io.StringIO()
    argv, threads, returncode = sys.argv, torch.get_num_threads(), 0
    sys.argv = ["ecode.train", *map(str, args)]
    try:
        with (
            working_directory(cwd),
            contextlib.redirect_stdout(out),
            contextlib.redirect_stderr(err),
            warnings.catch_warnings(),
        ):
            _show_warnings_as_a_process_does()
            try:
                main()
            except SystemExit as exit_:
                returncode = exit_.code if isinstance(exit_.code, int) else (0 if exit_.code is None else 1)
    finally:
        sys.argv = argv
        torch.set_num_threads(threads)  # the run sets its own torch_threads
    return subprocess.CompletedProcess(["ecode.train", *args], returncode, out.getvalue(), err.getvalue())


def cli_process(*args, cwd=ROOT) -> subprocess.CompletedProcess:
    """``python -m ecode.train *args`` from ``cwd``, run in a subprocess."""
    return subprocess.run([sys.executable, "-m", "ecode.train", *args], cwd=cwd, capture_output=True, text=True)
