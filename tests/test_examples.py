"""The examples run, on tiny budgets."""

import importlib.util
import math
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def load(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_scheduler_on_a_user_objective():
    design, score = load("scheduler_objective").main(["--max-resource", "9"])
    # the best design is near the optimum (0.7, -0.3) of the noisy objective
    assert math.dist(design, (0.7, -0.3)) < 0.6 and score > -0.5


def test_plain_torchrl_ppo_loop_with_ecode_parts():
    returns = load("plain_torchrl_ppo").main(["--frames", "400", "--frames-per-batch", "200"])
    assert set(returns) == {7.0, 12.0} and all(math.isfinite(r) for r in returns.values())


def test_custom_robot_from_yaml(tmp_path):
    design = load("custom_robot").main(
        ["--budget", "8000", "--max-resource", "3", "--frames-per-batch", "256", "--out", str(tmp_path)]
    )
    assert set(design) == {"thigh_length", "leg_length", "foot_radius"}
    assert all(0.5 <= v <= 2.0 for v in design.values())
    assert (tmp_path / "long_legged_hopper.yaml").exists()
