"""Sweeps through Hydra's launchers, then `python -m ecode.report` on them."""

import json
import subprocess
import sys

import pytest

from ecode.plots import final_policy_spans
from ecode.report import find_runs, report, welch_p_value
from tests.cli import ROOT, TINY, cli


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """A 2 schedulers x 2 seeds CartPole sweep run by the joblib launcher (two at a time)."""
    sweep_dir = tmp_path_factory.mktemp("sweep")
    out = cli(
        "-m",
        "hydra/launcher=local",
        "scheduler=hyperband,ecode",
        "seed=range(0,2)",
        f"hydra.sweep.dir={sweep_dir}",
        *TINY,
    )
    assert out.returncode == 0, out.stderr
    return sweep_dir


def test_sweep_directories_are_named_by_env_scheduler_seed_and_settings(sweep):
    names = sorted(p.name for p in sweep.iterdir() if p.is_dir())
    assert [n.split(",")[0] for n in names] == [
        "cartpole_ecode_seed0",
        "cartpole_ecode_seed1",
        "cartpole_hyperband_seed0",
        "cartpole_hyperband_seed1",
    ]
    suffixes = {n.partition(",")[2] for n in names}  # TINY's overrides, one suffix for all
    assert len(suffixes) == 1 and suffixes.pop().startswith("budget.total_steps=1600,final_eval_episodes=2,")
    for name in names:
        assert json.loads((sweep / name / "summary.json").read_text())["n_trials"] == 6


@pytest.mark.slow
def test_submitit_local_launcher_runs_a_sweep(tmp_path):
    out = cli("-m", "hydra/launcher=submitit_local", "seed=range(0,2)", f"hydra.sweep.dir={tmp_path}", *TINY)
    assert out.returncode == 0, out.stderr
    runs = sorted(tmp_path.glob("cartpole_*"))
    assert [p.name.split(",")[0] for p in runs] == ["cartpole_ecode_seed0", "cartpole_ecode_seed1"]
    assert all((p / "summary.json").exists() for p in runs)


def test_report_tables_and_plots(sweep, tmp_path):
    out_md, figures = tmp_path / "report.md", tmp_path / "figures"
    done = subprocess.run(
        [sys.executable, "-m", "ecode.report", str(sweep), "--out", str(out_md), "--plots", str(figures)],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    text = out_md.read_text()
    runs = find_runs([sweep])
    ecode_finals = [r.summary["final_return_mean"] for r in runs if r.summary["scheduler"] == "ecode"]
    mean = sum(ecode_finals) / 2
    assert "## Final return (Table 2)" in text and f"{mean:.1f} ± " in text and "(n=2, 1,600); paper 464.1" in text
    assert "| cartpole | ECoDe | HyperBand |" in text  # the t-test row
    assert "## CartPole pole length per budget (Table 3" in text
    assert "## Wall time per run (Table 4)" in text
    pngs = sorted(p.name for p in figures.glob("*.png"))
    assert pngs == [
        "best_so_far_cartpole.png",
        "brackets_cartpole_ecode_seed0.png",
        "brackets_cartpole_hyperband_seed0.png",
        "design_vs_score_cartpole.png",
        "search_cartpole_ecode_seed0.png",
        "search_cartpole_hyperband_seed0.png",
        "training_cartpole_ecode_seed0.png",
        "training_cartpole_hyperband_seed0.png",
    ]
    assert all((figures / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for name in pngs)


def test_each_trial_records_its_ppo_iterations_as_logged(sweep):
    for run in find_runs([sweep]):
        spans = [t["ppo_iterations"] for t in run.trials]
        logged = (run.path / "logs" / "ecode" / "scalars" / "ppo" / "frames.csv").read_text().splitlines()
        assert spans[0][0] == 0 and spans[-1][1] == len(logged) > 0
        # back to back; trials trained together (a shared UPN's rung) share one span
        assert all(a == b or a[1] == b[0] for a, b in zip(spans, spans[1:]))


def test_training_curve_follows_the_final_policy(sweep):
    for run in find_runs([sweep]):
        spans = final_policy_spans(run)
        best = next(t for t in run.trials if t["trial_id"] == run.summary["best_trial"])
        assert spans[-1][1] == best["ppo_iterations"][1]  # final_policy=best: the weights as the best trial ended
        if run.summary["policy_mode"] == "shared":  # the UPN trained on every trial until then
            assert spans[0][0] == 0 and all(a[1] == b[0] for a, b in zip(spans, spans[1:]))
        else:  # the best design's own policy: its trials from rung 0 to the best one's
            assert len(spans) == best["rung"] + 1
            owners = [next(t for t in run.trials if tuple(t["ppo_iterations"]) == span) for span in spans]
            assert {t["config_id"] for t in owners} == {best["config_id"]}


def test_training_curve_under_latest_runs_to_the_best_designs_last_trial(tmp_path):
    from ecode.report import Run

    def trial(trial_id, config_id, span):
        return {"trial_id": trial_id, "config_id": config_id, "ppo_iterations": span}

    trials = [trial(0, 0, [0, 4]), trial(1, 1, [0, 4]), trial(2, 1, [4, 10]), trial(3, 2, [10, 12])]
    summary = {"best_trial": 1, "policy_mode": "shared", "final_policy": "latest"}
    assert final_policy_spans(Run(tmp_path, summary, trials)) == [(0, 4), (4, 10)]  # up to config 1's last trial
    assert final_policy_spans(Run(tmp_path, {**summary, "final_policy": "best"}, trials)) == [(0, 4)]
    assert final_policy_spans(Run(tmp_path, {**summary, "final_policy": "last"}, trials))[-1] == (10, 12)


def test_report_of_a_directory_without_runs_is_a_one_line_error(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "ecode.report", str(tmp_path)], cwd=ROOT, capture_output=True, text=True
    )
    assert done.returncode == 2
    assert done.stderr.strip() == f"ecode.report: error: no summary.json under {tmp_path}: no finished runs to report"


def test_welch_p_value_matches_the_textbook_case():
    # t = -2.191, Welch-Satterthwaite df = 6: two-sided p = 0.0710
    assert welch_p_value([1.0, 2.0, 3.0, 4.0], [3.0, 4.0, 5.0, 6.0]) == pytest.approx(0.0710, abs=1e-4)
    assert welch_p_value([1.0], [2.0, 3.0]) is None


def test_report_tests_each_step_of_the_papers_order(tmp_path):
    for scheduler, finals in (("ecode", [9.0, 10.0]), ("hyperband", [5.0, 6.0]), ("random_search", [1.0, 2.0])):
        for seed, final in enumerate(finals):
            run_dir = tmp_path / f"acrobot_{scheduler}_seed{seed}"
            run_dir.mkdir()
            (run_dir / "summary.json").write_text(
                json.dumps(
                    {
                        "env": "acrobot",
                        "scheduler": scheduler,
                        "seed": seed,
                        "budget_steps": 1000,
                        "final_return_mean": final,
                        "wall_time_s": 1.0,
                        "best_design": {},
                    }
                )
            )
    text = report(find_runs([tmp_path]))
    p = welch_p_value([5.0, 6.0], [1.0, 2.0])
    assert f"| acrobot | HyperBand | RandomSearch | 5.5 ± 0.5 | 1.5 ± 0.5 | yes | {p:.3g} |" in text
    assert "| acrobot | ECoDe | RandomSearch | 9.5 ± 0.5 | 1.5 ± 0.5 | yes |" in text
    assert "| acrobot | RandomSearch | HyperBand |" not in text


def test_order_has_no_verdict_on_an_env_the_paper_has_no_numbers_for(tmp_path):
    # the paper reports no final return on AntBroken, so there is no order of its to agree with
    for scheduler, final in (("ecode", 2000.0), ("random_search", 800.0)):
        run_dir = tmp_path / f"ant_broken_{scheduler}_seed0"
        run_dir.mkdir()
        summary = {"env": "ant_broken", "scheduler": scheduler, "seed": 0, "budget_steps": 1000}
        (run_dir / "summary.json").write_text(
            json.dumps({**summary, "final_return_mean": final, "wall_time_s": 1.0, "best_design": {}})
        )
    text = report(find_runs([tmp_path]))
    assert "| ant_broken | – | ECoDe > RandomSearch | – |" in text


def test_a_scheduler_run_on_one_env_only_leaves_a_dash_on_the_others(tmp_path):
    # a sweep in progress: HyperBand has finished on CartPole, not yet on Acrobot
    for env, scheduler, final in (
        ("cartpole", "ecode", 480.0),
        ("cartpole", "hyperband", 300.0),
        ("acrobot", "ecode", -9.0),
    ):
        run_dir = tmp_path / f"{env}_{scheduler}_seed0"
        run_dir.mkdir()
        summary = {"env": env, "scheduler": scheduler, "seed": 0, "budget_steps": 1000, "final_return_mean": final}
        design = {"pole_length": 1.4} if env == "cartpole" else {}
        (run_dir / "summary.json").write_text(json.dumps({**summary, "wall_time_s": 1.0, "best_design": design}))
    text = report(find_runs([tmp_path]))
    row = next(line for line in text.splitlines() if line.startswith("| HyperBand |"))
    assert "300.0" in row and "–" in row


def test_a_single_seed_reports_its_value_without_a_standard_error(tmp_path):
    # one seed has no spread, so "± 0.0" would claim a certainty the data does not have
    for env, seed, final in (("max_humanoid", 0, 852.0), ("hopper", 1, 900.0)):
        run_dir = tmp_path / f"{env}_ecode_seed{seed}"
        run_dir.mkdir()
        summary = {"env": env, "scheduler": "ecode", "seed": seed, "budget_steps": 1000, "final_return_mean": final}
        (run_dir / "summary.json").write_text(json.dumps({**summary, "wall_time_s": 60.0, "best_design": {}}))
    text = report(find_runs([tmp_path]))
    assert "852.0 (n=1, 1,000)" in text
    assert "± 0.0" not in text


def test_found_designs_give_each_parameters_median_ratio_and_range(tmp_path):
    designs = {
        "ecode": [(0.1, 1.9), (0.3, 1.0), (0.2, 2.0)],
        "hyperband": [(1.0, 1.0), (1.5, 0.5)],
    }
    for scheduler, links in designs.items():
        for seed, (first, second) in enumerate(links):
            run_dir = tmp_path / f"acrobot_{scheduler}_seed{seed}"
            run_dir.mkdir()
            design = {"link_length_1": first, "link_length_2": second, "link_mass_1": 1.0, "link_mass_2": 1.0}
            summary = {"env": "acrobot", "scheduler": scheduler, "seed": seed, "budget_steps": 1000}
            summary |= {"final_return_mean": -5.0, "wall_time_s": 1.0, "best_design": design}
            (run_dir / "summary.json").write_text(json.dumps(summary))
    text = report(find_runs([tmp_path]), ["designs"], note="What the page tests.")
    assert text.index("What the page tests.") < text.index("## Found designs")
    assert "| parameter | default | HyperBand (n=2) | ECoDe (n=3) |" in text
    # Acrobot-v1's links are 1.0 long by default: the median is also the ratio
    assert "| link_length_1 | 1 | 1.25 (1.25×) [1, 1.5] | 0.2 (0.20×) [0.1, 0.3] |" in text
    assert "| link_length_2 | 1 | 0.75 (0.75×) [0.5, 1] | 1.9 (1.90×) [1, 2] |" in text
    assert "## Final return" not in text


def test_report_puts_the_paper_beside_our_numbers(sweep):
    text = report(find_runs([sweep]))
    assert "paper 432.3 ± 9.1" in text and "paper 464.1 ± 7.9" in text


def test_collected_runs_report_as_their_run_directories_do(sweep, tmp_path):
    from ecode.report import collect
    from ecode.rundata import RUNS_FILE, TRIALS_FILE

    folder = tmp_path / "table"
    assert collect([sweep], folder) == 4
    first = (folder / RUNS_FILE).read_bytes(), (folder / TRIALS_FILE).read_bytes()
    assert collect([sweep], folder) == 4  # collected again: the same rows, the same bytes
    assert ((folder / RUNS_FILE).read_bytes(), (folder / TRIALS_FILE).read_bytes()) == first
    from_dirs, from_data = find_runs([sweep]), find_runs([folder])
    assert [r.trials for r in from_data] == [r.trials for r in from_dirs]
    assert report(from_data) == report(from_dirs)
    started = tmp_path / "started"  # a sweep whose first run has not finished yet
    (started / "hopper_ecode_seed0").mkdir(parents=True)
    assert collect([started], folder) == 4
    assert ((folder / RUNS_FILE).read_bytes(), (folder / TRIALS_FILE).read_bytes()) == first
    sizes = sum(p.stat().st_size for p in folder.iterdir())
    assert sizes < sum(p.stat().st_size for p in sweep.rglob("*") if p.is_file()) / 20


def test_report_of_collected_runs_writes_the_chosen_tables(sweep, tmp_path):
    folder, page = tmp_path / "table3", tmp_path / "table3" / "index.md"
    done = subprocess.run(
        [sys.executable, "-m", "ecode.report", str(sweep), "--collect", str(folder), "--tables", "table3"]
        + ["--out", str(page)],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    text = page.read_text()
    assert "## CartPole pole length per budget" in text and "## Final return" not in text
    with pytest.raises(ValueError, match="tables table9 unknown: choose from table2, table3, table4, designs"):
        report(find_runs([folder]), ["table9"])


def test_aggregate_normalises_on_the_papers_scale_and_brackets_the_iqm():
    from ecode.report import PAPER_FINAL_RETURN, iqm_with_ci, paper_normalized

    assert paper_normalized("cartpole", PAPER_FINAL_RETURN["ecode"]["cartpole"][0]) == pytest.approx(1.0)
    assert paper_normalized("cartpole", PAPER_FINAL_RETURN["random_search"]["cartpole"][0]) == pytest.approx(0.0)
    assert paper_normalized("max_humanoid", 1.0) is None  # no paper numbers to scale by
    iqm, low, high = iqm_with_ci({"a": [0.0, 0.5, 1.0, 1.5], "b": [0.8, 1.2]}, samples=300)
    assert low < iqm < high
    assert iqm_with_ci({"a": [1.0, 1.0], "b": [1.0]}, samples=50) == (1.0, 1.0, 1.0)


def test_figures_come_from_the_reported_runs_not_the_also_runs(sweep, tmp_path):
    from ecode.report import main

    own = sorted(p for p in sweep.iterdir() if p.is_dir() and "_ecode_" in p.name)[0]
    figures, page = tmp_path / "figures", tmp_path / "index.md"
    main([str(own), "--also", str(sweep), "--plots", str(figures), "--out", str(page), "--tables", "table2"])
    names = sorted(p.name for p in figures.iterdir())
    assert any("_ecode_" in n for n in names)
    assert not any("hyperband" in n for n in names)  # the --also runs are reported, not drawn
    assert "HyperBand" in page.read_text()
