"""Compact run data: run identities and round trips."""

import gzip
import json

from ecode.rundata import JOURNAL_FILE, TRIALS_FILE, load_data, merge_data, read_trials, run_id, write_data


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
