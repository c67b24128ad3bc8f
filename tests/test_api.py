"""ecode.run: a search from a notebook, on the CLI's code path."""

import json

import pytest

import ecode
from ecode.api import default_run_dir, settings_dirname
from ecode.config import compose
from tests.cli import TINY, cli


def test_a_notebook_run_returns_the_best_design_its_return_and_the_trials(tmp_path):
    result = ecode.run(
        "cartpole", "ecode", seed=0, overrides=[o for o in TINY if o != "progress=false"], run_dir=tmp_path
    )
    assert set(result.best_design) == {"pole_length"}
    assert result.final_return == result.summary["final_return_mean"] is not None
    assert len(result.trials) == result.summary["n_trials"] == 6
    assert result.paths["summary"] == tmp_path / "summary.json" and "best_policy" in result.paths
    # the same search from the CLI, in another directory: the same numbers
    out = cli(f"hydra.run.dir={tmp_path / 'cli'}", *TINY)
    assert out.returncode == 0, out.stderr
    cli_summary = json.loads((tmp_path / "cli" / "summary.json").read_text())
    for key in ("best_design", "best_score", "final_returns", "env_steps", "settings"):
        assert cli_summary[key] == result.summary[key], key


def test_a_bad_override_is_one_line_naming_its_key():
    with pytest.raises(ValueError, match=r"^ppo.epochs=two is invalid"):
        ecode.run("cartpole", overrides=["ppo.epochs=two"])


def test_the_default_run_directory_names_the_non_default_settings():
    cfg = compose(["env=hopper", "seed=3", "ppo.lr=0.01"])
    assert default_run_dir(cfg, ["ppo.lr=0.01", "progress=false"]).as_posix() == "runs/hopper/ecode/seed3,ppo.lr=0.01"
    assert default_run_dir(cfg).as_posix() == "runs/hopper/ecode/seed3"
    assert settings_dirname(["env.nthread=1", "b=2", "a=1"]) == "a=1,b=2"


@pytest.mark.slow
def test_a_sweep_over_a_ppo_key_gives_each_job_its_own_directory(tmp_path):
    out = cli("-m", "hydra/launcher=local", "ppo.lr=0.01,0.0001", f"hydra.sweep.dir={tmp_path}", *TINY)
    assert out.returncode == 0, out.stderr
    summaries = sorted(tmp_path.glob("*/summary.json"))
    assert len(summaries) == 2 and summaries[0].parent != summaries[1].parent
    assert all("ppo.lr=" in p.parent.name for p in summaries)
    first, second = (json.loads(p.read_text()) for p in summaries)
    assert first["settings"] != second["settings"]
    assert (first["best_score"], first["final_returns"]) != (second["best_score"], second["final_returns"])
