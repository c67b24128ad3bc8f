"""Suite-wide setup: one torch thread, as ``python -m ecode.train`` uses (``torch_threads: 1``), and seeded
random generators at the start of every test.

Small MLPs gain little from more threads and lose much when the cores are busy, so in-process tests run as the
CLI does. The suite runs in parallel (pytest-xdist), where the tests before a test differ from run to run: each
test starts from the same generator states, so that none depends on which tests ran before it.
"""

import random

import numpy as np
import pytest
import torch

import ecode  # noqa: F401 - first, so that MUJOCO_GL is set before any test module's torchrl imports MuJoCo

torch.set_num_threads(1)


@pytest.fixture(autouse=True)
def _seeded_generators():
    random.seed(0)
    np.random.seed(0)
    torch.manual_seed(0)
