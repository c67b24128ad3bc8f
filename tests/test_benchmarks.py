"""Each benchmark script starts as its docstring's ``Usage:`` line says, from the repository root.

``python benchmarks/x.py`` puts ``benchmarks/`` first on ``sys.path`` and ``python -m benchmarks.x`` the current
directory, so a script that imports ``benchmarks.throughput`` works only in the second form. One subprocess runs
every script's ``--help`` both ways Python would (``runpy``), so torch is imported once, not once per script.
"""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = sorted(p for p in (ROOT / "benchmarks").glob("*.py") if p.name != "__init__.py")

# Runs each (form, target) in a clean module state for benchmarks' own modules, as a fresh interpreter would.
RUNNER = r"""
import json, runpy, sys
results = {}
root_path = list(sys.path)
for form, target in json.loads(sys.argv[1]):
    for name in [m for m in sys.modules if m == "benchmarks" or m.startswith("benchmarks.") or m in NAMES]:
        del sys.modules[name]
    sys.path[:] = ([target.rsplit("/", 1)[0]] + root_path[1:]) if form == "script" else root_path
    sys.argv = [target, "--help"]
    try:
        if form == "script":
            runpy.run_path(target, run_name="__main__")
        else:
            runpy.run_module(target, run_name="__main__", alter_sys=True)
        results[target] = "no exit"
    except SystemExit as exit:
        results[target] = "ok" if exit.code in (0, None) else f"exit {exit.code}"
    except Exception as err:
        results[target] = f"{type(err).__name__}: {err}"
print("RESULTS" + json.dumps(results))
"""


def usage(script: Path) -> tuple[str, str]:
    """(form, target) of the script's documented command: ("script", path) or ("module", dotted name)."""
    text = script.read_text()
    match = re.search(r"Usage:\s*\n\s*python (-m (\S+)|(\S+\.py))", text)
    assert match, f"{script.name} has no 'Usage:' line starting 'python benchmarks/...' or 'python -m benchmarks...'"
    if match.group(2):
        return "module", match.group(2)
    return "script", str(ROOT / match.group(3))


def test_every_benchmark_starts_as_its_usage_line_says():
    targets = [usage(s) for s in SCRIPTS]
    for (form, target), script in zip(targets, SCRIPTS):  # the documented command names the script itself
        assert (target == str(script)) if form == "script" else (target == f"benchmarks.{script.stem}"), target
    names = {s.stem for s in SCRIPTS}
    out = subprocess.run(
        [sys.executable, "-c", f"NAMES = {sorted(names)!r}\n" + RUNNER, json.dumps(targets)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    results = json.loads(out.stdout.rsplit("RESULTS", 1)[1])
    failed = {target: result for target, result in results.items() if result != "ok"}
    assert not failed, failed
    assert len(results) == len(SCRIPTS) >= 10


def test_paper_sweeps_skip_the_runs_already_collected(tmp_path, monkeypatch):
    import doctest

    from benchmarks import paper

    assert doctest.testmod(paper).failed == 0
    page = tmp_path / "docs" / "results" / "table3"
    page.mkdir(parents=True)
    done = {"env": "cartpole", "scheduler": "ecode", "seed": 1, "settings": "budget.total_steps=710000"}
    page.joinpath("runs.jsonl").write_text(json.dumps(done) + "\n" + json.dumps({**done, "seed": 2, "settings": ""}))
    monkeypatch.setattr(paper, "ROOT", tmp_path)
    collected = paper.collected_runs("table3")
    assert collected == {("cartpole", "ecode", 1, "budget.total_steps=710000"), ("cartpole", "ecode", 2, "")}
    # seed 2 ran at another budget, so only seed 1 is skipped
    sweep = "env=cartpole scheduler=ecode seed=range(0,3) budget.total_steps=710000"
    assert paper.pending_sweeps(sweep, collected) == ["env=cartpole scheduler=ecode seed=0,2 budget.total_steps=710000"]
    assert paper.collected_runs("table2") == set()


def test_paper_sweeps_rerun_a_run_played_under_another_policy_than_its_envs(tmp_path, monkeypatch):
    from benchmarks import paper

    page = tmp_path / "docs" / "results" / "table2"
    page.mkdir(parents=True)
    run = {"env": "hopper", "scheduler": "ecode", "settings": ""}  # hopper plays `latest`, cartpole `best`
    runs = [
        {**run, "seed": 0, "final_policy": "best"},
        {**run, "seed": 1, "final_policy": "latest"},
        {**run, "seed": 2, "final_policy": "best", "settings": "final_policy=best"},  # chosen: current
        {**run, "env": "cartpole", "seed": 0},  # no final_policy recorded: best
    ]
    page.joinpath("runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in runs))
    monkeypatch.setattr(paper, "ROOT", tmp_path)
    collected = paper.collected_runs("table2")
    assert collected == {
        ("hopper", "ecode", 1, ""),
        ("hopper", "ecode", 2, "final_policy=best"),
        ("cartpole", "ecode", 0, ""),
    }
    assert paper.pending_sweeps("env=hopper scheduler=ecode seed=range(0,2)", collected) == [
        "env=hopper scheduler=ecode seed=0"
    ]


def test_grad_clip_share_recovers_the_norms_before_the_clip():
    import torch

    from benchmarks.grad_clip_share import recording_norms, summarize
    from ecode.envs import make_env
    from ecode.upn import PPOConfig, make_upn
    from ecode.upn.ppo import PPOPolicy

    env = make_env("cartpole", num_envs=4, seed=0)
    torch.manual_seed(0)
    # a clip far below the gradient's norm, so that every step is clipped
    policy = PPOPolicy(*make_upn(env.observation_spec, env.action_spec), PPOConfig(epochs=2, max_grad_norm=1e-3))
    with torch.no_grad():
        data = env.rollout(16, policy.actor, break_when_any_done=False)
    clip = torch.nn.utils.clip_grad_norm_
    with recording_norms(policy, []) as records:
        policy.update(data)
    assert torch.nn.utils.clip_grad_norm_ is clip  # restored after the block
    assert len(records) == 2  # one minibatch of 64 per epoch
    for r in records:  # actor and critic share no parameter: their squared norms add up to the total's
        assert r["total"] > 1e-3
        assert r["actor"] ** 2 + r["critic"] ** 2 == pytest.approx(r["total"] ** 2, rel=1e-3)
    rows = summarize(records)
    assert rows[0]["clipped"] == 1.0 and rows[0]["scale"] < 1.0


def test_sample_efficiency_report_names_the_command_of_every_row(tmp_path):
    from benchmarks.sample_efficiency import write_report

    def row(method, seed, command=None):
        extra = {} if command is None else {"command": command}
        return {
            "env": "hopper",
            "method": method,
            "seed": seed,
            "budget": 100,
            **extra,
            "steps": 100,
            "wall_s": 1.0,
            "train_score": None,
            "returns": [float(seed), float(seed) + 2],
        }

    jsonl = tmp_path / "hopper.jsonl"
    rows = [row("defaults", 0, "cmd A"), row("defaults", 1, "cmd A"), row("x=1", 0, "cmd B"), row("old", 0)]
    jsonl.write_text("".join(json.dumps(r) + "\n" for r in rows))
    write_report(jsonl, 100, 2, "cmd C")
    text = jsonl.with_suffix(".md").read_text()
    # each command once, in the order its rows appear; a row without one counts as this command's
    assert re.findall(r"^- `(.*)`$", text, re.M) == ["cmd A", "cmd B", "cmd C"]
    assert "| hopper | defaults | 2 | 1.0, 2.0 | 1.5 ± 0.5 |" in text
    assert "| hopper | x=1 | 1 | 1.0 | 1.0 | –" in text  # one seed has no standard error
    assert "`defaults` are the env's defaults" in text
    assert "A row `A + k=v`" not in text  # no such row, so no such line


def test_sample_efficiency_legend_names_only_the_rows_it_has():
    from benchmarks.sample_efficiency import legend_of

    assert legend_of({"sb3", "x=1"}) == []
    (line, blank) = legend_of({"defaults", "tanh_normal + num_envs=16"})
    assert line.startswith("`defaults` are the env's defaults") and "`A + k=v`" in line and blank == ""


def test_final_policy_finds_the_best_and_the_last_trial_of_each_shared_run(tmp_path):
    import gzip

    from benchmarks.final_policy import load_trials, trial_rows

    def trial(run, trial_id, score, span, config_id=0, failed=False):
        return {
            "run": run,
            "trial_id": trial_id,
            "config_id": config_id,
            "bracket": trial_id,
            "rung": 0,
            "score": score,
            "ppo_iterations": span,
            "failed": failed,
        }

    ecode, hyperband = ["hopper", "ecode", 0, "", 100], ["hopper", "hyperband", 0, "", 100]
    rows = [  # out of order: trials are taken in trial_id order
        trial(ecode, 2, 5.0, [60, 100], config_id=1),
        trial(ecode, 0, 9.0, [0, 40], config_id=1),
        trial(ecode, 1, 99.0, [40, 60], failed=True),  # a failed trial is never the best one
        trial(hyperband, 0, 1.0, [0, 10]),
    ]
    path = tmp_path / "trials.jsonl.gz"
    with gzip.open(path, "wt") as f:
        f.writelines(json.dumps(r) + "\n" for r in rows)
    [row] = trial_rows(load_trials(path), envs=None)  # hyperband's per-design policies are not listed
    assert (row["best"]["trial_id"], row["last"]["trial_id"]) == (0, 2)
    assert row["after_best"] == pytest.approx(0.6) and row["last_is_best_config"]
    assert trial_rows(load_trials(path), envs=["walker2d"]) == []


def test_sample_efficiency_design_replaces_only_the_named_parameters():
    from benchmarks.sample_efficiency import design_of
    from ecode.envs import get_design_space

    space = get_design_space("humanoid")
    design = design_of("humanoid", {"left_foot_length": 1.4})
    i = space.names.index("left_foot_length")
    assert design[i] == 1.4
    assert design[:i] + design[i + 1 :] == space.default[:i] + space.default[i + 1 :]
    assert design_of("humanoid", {}) == space.default


def test_sample_efficiency_rejects_a_bad_design_before_any_run(capsys):
    from benchmarks.sample_efficiency import main

    with pytest.raises(SystemExit):
        main(["--envs", "hopper", "--no-sb3", "--settings", '{"label": "x", "design": {"wing": 1.0}}'])
    assert "'wing' is not one of hopper's" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--envs", "hopper", "--no-sb3", "--settings", '{"design": {"leg_length": 99.0}}'])
    assert "leg_length" in capsys.readouterr().err


def _trial(config_id, bracket, rung, score, failed=False):
    return {"config_id": config_id, "bracket": bracket, "rung": rung, "score": score, "failed": failed}


def test_promotion_score_pairs_each_promoted_design_with_its_next_rung():
    from benchmarks.promotion_score import promotion_groups, summarize

    kept_order = [_trial(c, 0, 0, s) for c, s in enumerate([5.0, 3.0, 1.0, 0.0])]
    kept_order += [_trial(c, 0, 1, s) for c, s in enumerate([50.0, 30.0, 10.0])]  # design 3 was not promoted
    reversed_order = [_trial(c, 1, 0, s) for c, s in [(7, 3.0), (8, 2.0), (9, 1.0)]]
    reversed_order += [_trial(7, 1, 1, 1.0), _trial(8, 1, 1, 2.0), _trial(9, 1, 1, 3.0, failed=True)]
    groups = promotion_groups(kept_order + reversed_order)
    assert groups == [[(5.0, 50.0), (3.0, 30.0), (1.0, 10.0)], [(3.0, 1.0), (2.0, 2.0)]]  # a failed trial drops out
    runs = {
        ("hopper", "ecode", 0): kept_order,
        ("hopper", "ecode", 1): [
            _trial(c, 0, r, s)
            for c, r, s in [(0, 0, 1.0), (1, 0, 2.0), (2, 0, 3.0), (0, 1, 3.0), (1, 1, 2.0), (2, 1, 1.0)]
        ],
    }
    (row,) = summarize(runs)
    assert (row["runs"], row["groups"], row["rho_groups"]) == (2, 2, 2)
    assert row["mean_rho"] == pytest.approx(0.0)  # +1 and -1
    assert row["leader_kept"] == 0.5


def test_promotion_score_rejects_a_dir_that_is_not_a_run(tmp_path, capsys):
    from benchmarks.promotion_score import main

    with pytest.raises(SystemExit):
        main(["--trials", "--runs", str(tmp_path), "--out", str(tmp_path / "out")])
    assert "not a run dir" in capsys.readouterr().err


def test_promotion_score_ranks_training_scores_against_deterministic_returns(tmp_path):
    from benchmarks.promotion_score import fixed_design_rows

    rows = [{"env": "hopper", "train_score": s, "returns": [r, r]} for s, r in [(1, 30), (2, 20), (3, 10)]]
    rows.append({"env": "hopper", "train_score": None, "returns": [0.0]})  # SB3's rows have no training score
    rows += [{"env": "walker2d", "train_score": 1, "returns": [1.0]}]  # too few to rank
    path = tmp_path / "rows.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    assert fixed_design_rows([path]) == [{"env": "hopper", "runs": 3, "rho": pytest.approx(-1.0)}]


def test_coadaptation_swarm_summary_counts_boundary_coordinates_and_distances():
    from benchmarks.coadaptation_swarm import summarize

    def found(designs, values):
        return [
            {"seed": s, "design": d, "value": v, "wall_time_s": 1.0} for s, (d, v) in enumerate(zip(designs, values))
        ]

    run = {
        "start_value": 0.5,
        "found": {
            "ecode": found([[1.0, -1.0], [1.0, 0.2]], [3.0, 1.0]),  # 3 of 4 coordinates on the box's edge
            "pyswarms": found([[0.0, 0.0], [0.5, 0.2]], [2.0, 2.0]),
        },
    }
    summary = summarize(run)
    ecode, pyswarms = summary["swarms"]["ecode"], summary["swarms"]["pyswarms"]
    assert ecode["value"] == (2.0, pytest.approx(1.0)) and pyswarms["value"] == (2.0, 0.0)
    assert (ecode["on_boundary"], pyswarms["on_boundary"]) == (0.75, 0.0)
    assert (ecode["spread"], pyswarms["spread"]) == (pytest.approx(1.2), 0.5)
    assert summary["between"] == pytest.approx((1.0 + 0.5) / 2)  # seed 0: 1.0 apart; seed 1: 0.5


def test_coadaptation_swarm_names_what_a_run_dir_lacks(tmp_path):
    import torch

    from benchmarks.coadaptation_swarm import run_dir_problem

    assert "lacks .hydra/config.yaml, trials.jsonl, policy.pt" in run_dir_problem(tmp_path)
    (tmp_path / ".hydra").mkdir()
    (tmp_path / ".hydra" / "config.yaml").write_text("{}\n")
    (tmp_path / "trials.jsonl").write_text("")
    torch.save({"policies": {"config0": {}}}, tmp_path / "policy.pt")  # a per-design run
    assert "no shared UPN" in run_dir_problem(tmp_path)
    torch.save({"policies": {"shared": {}}}, tmp_path / "policy.pt")
    assert run_dir_problem(tmp_path) is None


def test_final_policy_pools_only_the_runs_whose_two_policies_differ(tmp_path):
    from benchmarks.final_policy import pooled_markdown, pooled_rows

    played = [
        {"env": "ant", "seed": 0, "played": {"best": 10.0, "latest": 10.0, "last": 12.0}},  # the same policy
        {"env": "ant", "seed": 1, "played": {"best": 10.0, "latest": 14.0}},
        {"env": "ant", "seed": 2, "played": {"best": 20.0}},  # no latest kept
    ]
    (tmp_path / "ant.json").write_text(json.dumps({"played": played}))
    (tmp_path / "walker2d.json").write_text(
        json.dumps({"played": [{"env": "walker2d", "seed": 0, "played": {"best": 30.0, "latest": 28.0}}]})
    )
    rows = pooled_rows([tmp_path / "ant.json", tmp_path / "walker2d.json"])
    assert [(r["env"], r["seed"]) for r in rows] == [("ant", 0), ("ant", 1), ("walker2d", 0)]
    text = "\n".join(pooled_markdown(rows))
    assert "3 runs kept both policies; on 1 they play the same returns" in text
    assert "| all | 2 | 1 of 2 | 1.0 |" in text  # differences +4 and -2


def test_final_policy_pools_the_returns_runs_recorded_under_both_policies(tmp_path):
    from benchmarks.final_policy import pooled_markdown, pooled_rows

    def summary(env, scheduler, seed, best, latest, best_score=50.0):
        by_policy = {"best": best, "latest": latest} if best else {}
        return {
            "env": env,
            "scheduler": scheduler,
            "seed": seed,
            "best_score": best_score,
            "final_returns_by_policy": by_policy,
        }

    runs = [
        summary("ant", "hyperband", 0, [10.0, 12.0], [15.0, 17.0]),  # +5
        summary("ant", "ecode", 1, [8.0], [8.0]),  # the same returns
        summary("ant", "ecode", 2, None, None),  # recorded before runs kept both
        summary("humanoid", "ecode", 0, [30.0], [27.0]),  # -3
        summary("ant", "ecode", 4, [20.0], [20.0], best_score=70.0),  # a rerun that did not replay seed 4's search
    ]
    (tmp_path / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in runs))
    played = [  # ant ecode seed 1 was also played from its run dir: it counts once, as recorded
        {"env": "ant", "seed": 1, "run": "runs/paper/table2/ant_ecode_seed1", "played": {"best": 1.0, "latest": 9.0}},
        {"env": "ant", "seed": 3, "run": "runs/paper/table2/ant_ecode_seed3", "played": {"best": 1.0, "latest": 3.0}},
        {  # its best trial scored 50.0, as the recorded run's did: the same search, counted once
            "env": "ant",
            "seed": 1,
            "run": "runs/paper/table2/ant_ecode_seed1",
            "best": {"score": 50.0},
            "played": {"best": 1.0, "latest": 9.0},
        },
        {  # the recorded seed 4 scored 70.0: another search, so both count
            "env": "ant",
            "seed": 4,
            "run": "runs/paper/table2/ant_ecode_seed4",
            "best": {"score": 60.0},
            "played": {"best": 6.0, "latest": 4.0},
        },
    ]
    (tmp_path / "ant.json").write_text(json.dumps({"played": played}))
    rows = pooled_rows([tmp_path / "ant.json", tmp_path / "runs.jsonl"])
    assert sorted((r["env"], r["scheduler"], r["seed"]) for r in rows) == [
        ("ant", "ecode", 1),
        ("ant", "ecode", 3),
        ("ant", "ecode", 4),
        ("ant", "ecode", 4),
        ("ant", "hyperband", 0),
        ("humanoid", "ecode", 0),
    ]
    lines = pooled_markdown(rows)
    assert "6 runs kept both policies; on 2 they play the same returns" in lines[0]
    assert "| all | 4 | 2 of 4 | 0.5 |" in "\n".join(lines)  # +5, +2, -2, -3
    assert any(line.startswith("| ant | 3 | 2 of 3 | 1.7 |") for line in lines)
    assert "| humanoid | 1 | 0 of 1 | -3.0 | – | – |" in lines  # one pair: its difference, no test


def test_final_policy_counts_the_runs_a_switch_changes(tmp_path, capsys):
    from benchmarks.final_policy import main, retrained_rows
    from ecode.rundata import write_data

    def run(seed, best_trial, config_ids, recorded=False):
        summary = {"env": "ant", "scheduler": "ecode", "seed": seed, "settings": "", "budget_steps": 10}
        summary |= {"best_trial": best_trial, "final_returns_by_policy": {"best": [1.0]} if recorded else {}}
        return summary, [{"trial_id": i, "config_id": c} for i, c in enumerate(config_ids)]

    records = [
        run(0, 1, [0, 1, 2]),  # the best design (1) never trains again
        run(1, 0, [0, 1, 0]),  # it trains again in trial 2, returns not recorded
        run(2, 0, [0, 0], recorded=True),  # trains again, both recorded
    ]
    write_data(tmp_path / "table", records)
    hopper = [({**records[1][0], "env": "hopper"}, records[1][1])]
    write_data(tmp_path / "other", hopper)
    rows = retrained_rows([tmp_path / "table", tmp_path / "other"])
    assert rows == [
        {"env": "ant", "scheduler": "ecode", "runs": 3, "recorded": 1, "not": 1},
        {"env": "hopper", "scheduler": "ecode", "runs": 1, "recorded": 0, "not": 1},
    ]
    assert [r["env"] for r in retrained_rows([tmp_path / "table", tmp_path / "other"], ["hopper"])] == ["hopper"]
    main(["--retrained", str(tmp_path / "table"), "--out", str(tmp_path / "retrained")])
    assert "In all, 1 of 3 runs rerun to switch." in (tmp_path / "retrained.md").read_text()
    for flag in (["--retrained"], ["--to", "best", "--switch"]):
        with pytest.raises(SystemExit):
            main([*flag, str(tmp_path / "missing")])
        assert f"{flag[-1]} {tmp_path / 'missing'}: no runs.jsonl there" in capsys.readouterr().err
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "runs.jsonl").write_text("not json\n")
    with pytest.raises(SystemExit):
        main(["--retrained", str(tmp_path / "bad")])
    assert "not a table's collected runs (JSONDecodeError" in capsys.readouterr().err


def test_final_policy_switch_rewrites_what_it_can_and_leaves_the_rest_for_a_rerun(tmp_path, capsys):
    from benchmarks.final_policy import main
    from ecode.rundata import load_data, write_data

    def run(seed, best_trial, config_ids, by_policy=None):
        summary = {"env": "ant", "scheduler": "ecode", "seed": seed, "settings": "", "budget_steps": 10}
        summary |= {"best_trial": best_trial, "final_policy": "best", "final_returns": [2.0], "final_return_mean": 2.0}
        summary |= {"final_returns_by_policy": by_policy} if by_policy else {}
        return summary, [{"trial_id": i, "config_id": c} for i, c in enumerate(config_ids)]

    records = [
        run(0, 1, [0, 1, 2]),  # the best design never trains again: the same policy
        run(1, 0, [0, 1, 0]),  # it trains again, not recorded: left
        run(2, 0, [0, 0], by_policy={"best": [2.0], "latest": [4.0, 6.0]}),  # recorded
    ]
    write_data(tmp_path / "table", records)
    main(["--switch", str(tmp_path / "table"), "--to", "latest", "--out", str(tmp_path / "switched")])
    summaries = [summary for summary, _ in load_data(tmp_path / "table")]
    assert [s["final_policy"] for s in summaries] == ["latest", "best", "latest"]
    assert [s["final_return_mean"] for s in summaries] == [2.0, 2.0, 5.0]
    assert summaries[2]["final_returns"] == [4.0, 6.0] and summaries[2]["final_return_std"] == 1.0
    page = (tmp_path / "switched.md").read_text()
    assert "| table | ant | ecode | 1 | 2.0 | – | left for a rerun |" in page
    assert "| table | ant | ecode | 2 | 2.0 | 5.0 | recorded |" in page
    assert "In all, 2 of 3 runs switched; 1 left for a rerun." in page
    main(["--switch", str(tmp_path / "table"), "--to", "latest"])  # again: only the one left is listed
    assert "In all, 0 of 1 runs switched; 1 left for a rerun." in capsys.readouterr().out


def test_cross_play_replays_each_run_on_its_own_design_and_plays_the_others(tmp_path):
    from benchmarks.cross_play import cross_rows, load_runs, to_markdown
    from tests.cli import TINY, cli

    dirs = [tmp_path / "ecode", tmp_path / "hyperband"]
    for run_dir, scheduler in zip(dirs, ["ecode", "hyperband"]):
        assert cli("env=cartpole", f"scheduler={scheduler}", f"hydra.run.dir={run_dir}", *TINY).returncode == 0
    runs = load_runs([str(d) for d in dirs], episodes=2, seed=0)
    rows = cross_rows(runs, episodes=2, seed=0)
    assert [(r["policy"], r["design"]) for r in rows] == [
        ("ecode seed 0", "ecode seed 0"),
        ("ecode seed 0", "hyperband seed 0"),
        ("hyperband seed 0", "ecode seed 0"),
        ("hyperband seed 0", "hyperband seed 0"),
    ]
    assert [("final_return_mean" in r) for r in rows] == [True, False, False, True]
    page = to_markdown(rows, 2, "python -m benchmarks.cross_play ...")
    assert "| ecode | own design | 1 |" in page and "| hyperband | ecode | 1 |" in page


def test_cross_play_refuses_runs_of_several_envs(tmp_path):
    from benchmarks.cross_play import load_runs
    from tests.cli import TINY, cli

    for env in ["cartpole", "acrobot"]:
        assert cli(f"env={env}", f"hydra.run.dir={tmp_path / env}", *TINY).returncode == 0
    with pytest.raises(SystemExit, match=r"several envs \['acrobot', 'cartpole'\]"):
        load_runs([str(tmp_path / "cartpole"), str(tmp_path / "acrobot")], episodes=1, seed=0)


def test_cross_play_names_a_dir_that_is_not_a_finished_run(tmp_path):
    from benchmarks.cross_play import load_runs

    with pytest.raises(SystemExit, match=rf"^cross_play: {tmp_path} holds no summary.json"):
        load_runs([str(tmp_path)], episodes=1, seed=0)


def test_write_result_writes_the_data_and_the_page_beside_each_other(tmp_path):
    from benchmarks import write_result

    write_result(tmp_path / "deep" / "name.md", "# page\n", {"command": "python -m x", "rows": [{"a": 1}]})
    assert json.loads((tmp_path / "deep" / "name.json").read_text()) == {"command": "python -m x", "rows": [{"a": 1}]}
    assert (tmp_path / "deep" / "name.md").read_text() == "# page\n"
    write_result(None, "# nothing\n", {})  # no --out: the command only prints
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["deep", "name.json", "name.md"]


def test_paper_sweeps_run_one_command_a_run_and_start_none_after_last_start(tmp_path, monkeypatch):
    import argparse
    from datetime import datetime, timedelta, timezone

    from benchmarks import paper

    monkeypatch.setattr(paper, "ROOT", tmp_path)  # nothing collected: every run is pending
    steps = []
    monkeypatch.setattr(paper, "run_step", lambda command, dry_run, check=True: steps.append(command))
    args = argparse.Namespace(table="scalability", envs=None, schedulers=["hyperband"], extra=["x=1"], dry_run=True)
    paper.run_sweeps(argparse.Namespace(**vars(args), last_start=datetime.now() + timedelta(days=1)))
    runs = [
        paper.sweep_command("scalability", f"env=max_humanoid scheduler=hyperband seed={s}", ["x=1"]) for s in range(3)
    ]
    assert steps == [*runs, paper.report_command("scalability")]
    steps.clear()
    paper.run_sweeps(argparse.Namespace(**vars(args), last_start=datetime.now() - timedelta(minutes=1)))
    assert steps == []  # past the last start: no run, and no page to remake
    with pytest.raises(SystemExit):
        paper.main(["scalability", "--dry-run", "--last-start", "25:00"])
    evening = datetime(2026, 12, 24, 23, 40)  # HH:MM is its next occurrence: tomorrow once today's has passed
    assert paper.last_start_time("23:50", now=evening) == datetime(2026, 12, 24, 23, 50)
    assert paper.last_start_time("0:30", now=evening) == datetime(2026, 12, 25, 0, 30)
    utc = paper.last_start_time("2026-12-24T21:30+00:00")  # an offset: local time, comparable with now()
    assert utc.tzinfo is None and utc == datetime(2026, 12, 24, 21, 30, tzinfo=timezone.utc).astimezone().replace(
        tzinfo=None
    )


def test_design_share_counts_the_steps_within_each_radius_of_the_best_design(tmp_path, capsys):
    import gzip

    from benchmarks.design_share import main, step_shares

    best = {"pole_length": 1.0, "cart_mass": 1.0}
    ranges = {"pole_length": 2.0, "cart_mass": 1.0}
    trials = [
        {"design": dict(best), "steps": 10},
        {"design": {"pole_length": 1.1, "cart_mass": 1.0}, "steps": 30},  # gap 0.05 of the pole's range
        {"design": {"pole_length": 1.1, "cart_mass": 1.2}, "steps": 60},  # gap 0.2 of the mass's range
    ]
    assert step_shares(trials, best, ranges, [0.0, 0.05, 0.1, 0.25]) == pytest.approx([0.1, 0.4, 0.4, 1.0])
    run = {
        "env": "cartpole",
        "scheduler": "ecode",
        "seed": 3,
        "settings": "",
        "budget_steps": 100,  # with env, scheduler, seed and settings: the run id its trials carry
        "best_design": {"pole_length": 1.0},
        "final_return_mean": 7.0,
    }
    (tmp_path / "runs.jsonl").write_text(json.dumps(run) + "\n")
    with gzip.open(tmp_path / "trials.jsonl.gz", "wt") as out:
        for i, steps in enumerate([25, 75]):
            design = {"pole_length": 1.0 + i}
            out.write(
                json.dumps({"run": ["cartpole", "ecode", 3, "", 100], "trial_id": i, "design": design, "steps": steps})
                + "\n"
            )
    main(
        [
            "--table",
            str(tmp_path),
            "--envs",
            "cartpole",
            "--schedulers",
            "ecode",
            "--radii",
            "0",
            "1",
            "--out",
            str(tmp_path / "out"),
        ]
    )
    (row,) = json.loads((tmp_path / "out.json").read_text())["rows"]
    assert (row["seed"], row["env_steps"], row["shares"]) == (3, 100, [0.25, 1.0])
    with pytest.raises(SystemExit):
        main(["--table", str(tmp_path), "--envs", "hopper"])
    assert "no collected run" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--table", str(tmp_path / "missing")])
    assert "no collected run data there" in capsys.readouterr().err
