"""Compact run data: run identities and round trips."""

import gzip
import json

from ecode.rundata import (
    JOURNAL_FILE,
    TRIALS_FILE,
    best_trial_record,
    load_data,
    merge_data,
    read_trials,
    run_id,
    trained_after_best,
    write_data,
)


def summary(seed, settings=""):
    return {"env": "hopper", "scheduler": "ecode", "seed": seed, "settings": settings, "budget_steps": 100}


def test_seed_zero_is_stored_as_zero_not_as_missing(tmp_path):
    write_data(tmp_path, [(summary(0), [{"trial_id": 0}]), (summary(None), [{"trial_id": 1}])])
    with gzip.open(tmp_path / TRIALS_FILE, "rt") as lines:
        seeds = [json.loads(line)["run"][2] for line in lines]
    assert seeds == [0, None]
    assert [trials for _, trials in load_data(tmp_path)] == [[{"trial_id": 0}], [{"trial_id": 1}]]


def test_missing_settings_and_empty_settings_are_one_run():
    assert run_id(summary(3, settings=None)) == run_id(summary(3)) == ["hopper", "ecode", 3, "", 100]
    merged = merge_data([(summary(3, None), [{"trial_id": 0}])], [(summary(3), [{"trial_id": 1}])])
    assert merged == [(summary(3), [{"trial_id": 1}])]


def test_read_trials_of_a_run_dir_reads_what_is_written_so_far(tmp_path):
    assert read_trials(tmp_path) == []
    (tmp_path / JOURNAL_FILE).write_text('{"trial_id": 0, "score": 1.0}\n{"trial_id": 1, "score": 2.0}\n')
    assert [trial["score"] for trial in read_trials(tmp_path)] == [1.0, 2.0]


def trial(trial_id, config_id):
    return {"trial_id": trial_id, "config_id": config_id}


def test_best_trial_record_is_the_summary_best_trial_or_none():
    trials = [trial(0, 0), trial(1, 1)]
    assert best_trial_record({"best_trial": 1}, trials) == trial(1, 1)
    assert best_trial_record({"best_trial": 7}, trials) is None
    assert best_trial_record({}, trials) is None


def test_trained_after_best_counts_only_the_best_designs_later_trials():
    trials = [trial(0, 0), trial(1, 1), trial(2, 0), trial(3, 2)]
    assert trained_after_best({"best_trial": 0}, trials)  # design 0 trains again in trial 2
    assert not trained_after_best({"best_trial": 2}, trials)  # its last trial
    assert not trained_after_best({"best_trial": 1}, trials)  # design 1 trains once
    assert not trained_after_best({"best_trial": None}, trials)
