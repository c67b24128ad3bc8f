import ast
import json
import math
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

import ecode.schedulers as schedulers
from ecode.schedulers import (
    ECoDe,
    HyperBand,
    RandomSearch,
    Scheduler,
    Trial,
    hyperband_brackets,
    total_resource,
)

from ._helpers import KINDS, SPACE, Space, run, score_of

REPO = Path(__file__).resolve().parents[2]
PACKAGE = REPO / "ecode" / "schedulers"

LI_27_3 = {
    3: [(27, 1), (9, 3), (3, 9), (1, 27)],
    2: [(12, 3), (4, 9), (1, 27)],
    1: [(6, 9), (2, 27)],
    0: [(4, 27)],
}


def rung_summary(trials):
    """[(bracket, rung, n, r), ...] in visiting order."""
    out = []
    for t in trials:
        if out and out[-1][:2] == (t.bracket, t.rung):
            b, i, n, r = out[-1]
            assert r == t.resource
            out[-1] = (b, i, n + 1, r)
        else:
            out.append((t.bracket, t.rung, 1, t.resource))
    return out


def expected_summary(order):
    return [(f, i, n, r) for f in order for i, (n, r) in enumerate(LI_27_3[f])]


# ---------------------------------------------------------------- order


def test_hyperband_order():
    hb = HyperBand(SPACE, max_resource=27, eta=3)
    trials = run(hb)
    assert rung_summary(trials) == expected_summary([3, 2, 1, 0])
    assert hb.finished and hb.ask() is None and hb.ask() is None
    assert hb.total_resource == 423 == sum(t.resource for t in trials)
    assert hb.min_resource == 1
    assert hb.n_trials == len(trials) == 69
    assert [t.trial_id for t in trials] == list(range(len(trials)))


def test_ecode_order():
    ec = ECoDe(SPACE, max_resource=27, eta=3)
    trials = run(ec)
    assert rung_summary(trials) == expected_summary([0, 1, 2, 3])
    assert ec.total_resource == 423 and ec.min_resource == 1


def test_paper_table_rounding():
    hb = HyperBand(SPACE, max_resource=27, eta=3, rounding="paper_table")
    trials = run(hb)
    table = hyperband_brackets(27, 3, "paper_table")
    assert rung_summary(trials) == [(f, i, n, r) for f in [3, 2, 1, 0] for i, (n, r) in enumerate(table[f])]
    assert hb.total_resource == total_resource(table) == 270


def test_random_search():
    rs = RandomSearch(SPACE, max_resource=27, eta=3)
    trials = run(rs)
    assert len(trials) == 15 == rs.n_trials
    assert all(t.resource == 27 and t.bracket == 0 and t.rung == 0 for t in trials)
    assert [t.config_id for t in trials] == [t.trial_id for t in trials] == list(range(15))
    assert len({t.design for t in trials}) == 15
    assert rs.total_resource == 405 and rs.min_resource == 27
    assert RandomSearch(SPACE, max_resource=9, n_trials=4).total_resource == 36


def test_random_search_all_outstanding():
    rs = RandomSearch(SPACE, n_trials=5)
    trials = [rs.ask() for _ in range(5)]
    with pytest.raises(RuntimeError, match="tell the pending trials first"):
        rs.ask()
    for t in reversed(trials):
        rs.tell(t, score_of(t))
    assert rs.finished and rs.ask() is None


@pytest.mark.parametrize("kind", [HyperBand, ECoDe])
def test_promotions_are_top_scorers(kind):
    trials = run(kind(SPACE, max_resource=27, eta=3))
    by_rung = {}
    for t in trials:
        by_rung.setdefault((t.bracket, t.rung), []).append(t)
    designs = {}
    for (f, i), rung in by_rung.items():
        for t in rung:
            assert designs.setdefault(t.config_id, t.design) == t.design
        if i == 0:
            assert len({t.config_id for t in rung}) == len(rung)
            continue
        previous = by_rung[(f, i - 1)]
        ranked = sorted(previous, key=lambda t: (-score_of(t), t.trial_id))
        assert [t.config_id for t in rung] == [t.config_id for t in ranked[: len(rung)]]
        assert len(rung) == len(previous) // 3


def test_designs_in_bounds_and_fresh_per_bracket():
    space = Space(names=("x", "y", "z"), low=(-2.0, 0.0, 5.0), high=(-1.0, 0.0, 7.5))
    trials = run(HyperBand(space, max_resource=27, eta=3))
    for t in trials:
        assert len(t.design) == 3 and all(type(x) is float for x in t.design)
        assert all(lo <= x <= hi for x, lo, hi in zip(t.design, space.low, space.high))
        assert t.design[1] == 0.0
    fresh = [t for t in trials if t.rung == 0]
    assert len({t.config_id for t in fresh}) == len(fresh) == 27 + 12 + 6 + 4


def test_several_outstanding_in_a_rung_and_ask_while_pending():
    hb = HyperBand(SPACE, max_resource=27, eta=3)
    first = [hb.ask() for _ in range(27)]
    assert len(hb.pending) == 27
    with pytest.raises(RuntimeError, match="tell the pending trials first"):
        hb.ask()
    for t in first[:-1]:
        hb.tell(t, score_of(t))
    with pytest.raises(RuntimeError, match=r"trial_ids \[26\] are pending"):
        hb.ask()
    hb.tell(first[-1], score_of(first[-1]))
    nxt = hb.ask()
    assert (nxt.bracket, nxt.rung, nxt.resource) == (3, 1, 3)


# ---------------------------------------------------------------- tell / best


def test_tell_errors():
    hb = HyperBand(SPACE)
    t = hb.ask()
    with pytest.raises(ValueError, match="unknown"):
        hb.tell(Trial(99, 99, 3, 0, (0.1, 0.1), 1), 0.0)
    with pytest.raises(ValueError, match="unknown"):
        hb.tell(Trial(t.trial_id, t.config_id, t.bracket, t.rung, t.design, 5), 0.0)
    with pytest.raises(ValueError, match="score='x'"):
        hb.tell(t, "x")
    hb.tell(t, 1.0)
    with pytest.raises(ValueError, match=f"trial_id={t.trial_id} was already told"):
        hb.tell(t, 1.0)
    # an equal trial (e.g. rebuilt from a dict) is accepted
    t2 = hb.ask()
    hb.tell(Trial.from_dict(json.loads(json.dumps(t2.to_dict()))), 0.5)


def test_best_picks_max_and_breaks_ties():
    hb = HyperBand(SPACE)
    with pytest.raises(RuntimeError, match="none was told"):
        hb.best()
    trials = run(hb)
    best, score = hb.best()
    assert score == max(score_of(t) for t in trials)
    # the winning design is re-evaluated at larger resources: tie -> largest resource
    winners = [t for t in trials if score_of(t) == score]
    assert best.resource == max(t.resource for t in winners)
    assert best.trial_id == min(t.trial_id for t in winners if t.resource == best.resource)
    assert len(hb.results) == len(trials)


def test_best_tie_on_resource_prefers_earlier_trial():
    rs = RandomSearch(SPACE, n_trials=3)
    trials = run(rs, score=lambda t: 1.0)
    assert rs.best() == (trials[0], 1.0)


def test_nan_is_a_failure():
    hb = HyperBand(SPACE, max_resource=9, eta=3)
    # first bracket F=2: (9,1)(3,3)(1,9); make every design's score NaN except two
    rung0 = [hb.ask() for _ in range(9)]
    for k, t in enumerate(rung0):
        hb.tell(t, {4: -5.0, 7: -6.0}.get(k, math.nan))
    promoted = [hb.ask() for _ in range(3)]
    assert [p.config_id for p in promoted[:2]] == [rung0[4].config_id, rung0[7].config_id]
    assert promoted[2].config_id == rung0[0].config_id  # NaN ties -> earliest trial_id
    assert dict((t.trial_id, s) for t, s in hb.results)[0] == -math.inf
    assert hb.best() == (rung0[4], -5.0)


def test_all_nan_best_is_minus_inf():
    rs = RandomSearch(SPACE, n_trials=2)
    run(rs, score=lambda t: float("nan"))
    trial, score = rs.best()
    assert trial.trial_id == 0 and score == -math.inf


# ---------------------------------------------------------------- state


def continue_run(scheduler, pending, score=score_of):
    """Tells ``pending`` then runs to the end; returns the later asks."""
    for t in pending:
        scheduler.tell(t, score(t))
    return run(scheduler, score)


@pytest.mark.parametrize("kind", KINDS)
def test_state_dict_round_trip_at_every_point(kind):
    """Cut after every ask (mid-rung with one trial pending) and after every
    tell; a restored scheduler must then ask exactly what the original asks."""
    reference = run(kind(SPACE, max_resource=27, eta=3, seed=3))
    for cut in range(len(reference) + 1):
        for with_pending in (False, True):
            original = kind(SPACE, max_resource=27, eta=3, seed=3)
            pending = []
            for k in range(cut):
                t = original.ask()
                assert t == reference[k]
                if with_pending and k == cut - 1:
                    pending = [t]
                else:
                    original.tell(t, score_of(t))
            state = json.loads(json.dumps(original.state_dict(), allow_nan=False))
            restored = kind(SPACE, max_resource=27, eta=3, seed=3)
            restored.load_state_dict(state)
            assert restored.pending == original.pending == tuple(pending)
            assert restored.finished == original.finished
            a = continue_run(original, pending)
            b = continue_run(restored, pending)
            assert a == b == reference[cut:]
            assert original.best() == restored.best()
            assert original.state_dict() == restored.state_dict()


def test_state_dict_mid_rung_many_pending_and_minus_inf():
    hb = ECoDe(SPACE, max_resource=27, eta=3, seed=7)
    ref = ECoDe(SPACE, max_resource=27, eta=3, seed=7)
    scores = lambda t: math.nan if t.trial_id % 4 == 0 else score_of(t)  # noqa: E731
    expected = run(ref, scores)
    asked = [hb.ask() for _ in range(4)]  # bracket 0: (4, 27)
    for t in asked:
        hb.tell(t, scores(t))
    asked += [hb.ask() for _ in range(3)]  # 3 of bracket 1's (6, 9)
    hb.tell(asked[4], scores(asked[4]))
    state = hb.state_dict()
    text = json.dumps(state, allow_nan=False)
    assert '"-inf"' in text
    restored = ECoDe(SPACE, max_resource=27, eta=3, seed=7)
    restored.load_state_dict(json.loads(text))
    assert restored.pending == tuple(asked[5:]) == hb.pending
    assert restored.best() == hb.best()
    rest = continue_run(restored, asked[5:], scores)
    assert asked + rest == expected
    assert restored.best() == ref.best()


def test_load_state_dict_checks_config():
    hb = HyperBand(SPACE, seed=1)
    state = hb.state_dict()
    with pytest.raises(ValueError, match="scheduler='HyperBand'"):
        ECoDe(SPACE, seed=1).load_state_dict(state)
    with pytest.raises(ValueError, match="seed=1"):
        HyperBand(SPACE, seed=2).load_state_dict(state)
    with pytest.raises(ValueError, match="schedule"):
        HyperBand(SPACE, max_resource=9, seed=1).load_state_dict(state)
    with pytest.raises(ValueError, match="version"):
        HyperBand(SPACE, seed=1).load_state_dict({**state, "version": 99})


def test_state_dict_is_a_copy():
    hb = HyperBand(SPACE)
    state = hb.state_dict()
    state["rng"]["state"]["state"] = 0
    state["trials"].append("junk")
    assert hb.ask() == HyperBand(SPACE).ask()


# ---------------------------------------------------------------- determinism


@pytest.mark.parametrize("kind", KINDS)
def test_same_seed_same_designs(kind):
    a = [t.design for t in run(kind(SPACE, seed=11))]
    b = [t.design for t in run(kind(SPACE, seed=11))]
    c = [t.design for t in run(kind(SPACE, seed=12))]
    assert a == b
    assert a != c and set(a).isdisjoint(c)


# ---------------------------------------------------------------- validation


def test_constructor_validation():
    with pytest.raises(ValueError, match="eta=1"):
        HyperBand(SPACE, eta=1)
    with pytest.raises(ValueError, match="max_resource=0"):
        ECoDe(SPACE, max_resource=0)
    with pytest.raises(ValueError, match="rounding='x'"):
        HyperBand(SPACE, rounding="x")
    with pytest.raises(ValueError, match="n_trials=0"):
        RandomSearch(SPACE, n_trials=0)
    with pytest.raises(ValueError, match="seed=-1"):
        RandomSearch(SPACE, seed=-1)
    with pytest.raises(ValueError, match="low=2.0, high=1.0"):
        HyperBand(Space(names=("a",), low=(2.0,), high=(1.0,)))
    with pytest.raises(ValueError, match="same length"):
        HyperBand(Space(names=("a",), low=(0.0, 0.0), high=(1.0, 1.0)))
    with pytest.raises(TypeError, match="must have .names"):
        HyperBand(object())
    with pytest.raises(ValueError, match="must not increase"):
        Scheduler(SPACE, [(0, [(2, 1), (3, 2)])])


def test_m1_single_trial_schedules():
    for kind in KINDS:
        trials = run(kind(SPACE, max_resource=1, eta=3))
        assert [(t.bracket, t.rung, t.resource) for t in trials] == [(0, 0, 1)] * len(trials)
    assert len(run(HyperBand(SPACE, max_resource=1))) == 1


# ---------------------------------------------------------------- hygiene


def test_import_does_not_import_torch():
    code = (
        "import sys, ecode.schedulers\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
        "('torch', 'torchrl', 'tensordict'))\n"
        "assert not bad, bad\n"
    )
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_package_imports_only_stdlib_numpy_and_itself():
    for path in PACKAGE.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                roots = [alias.name.split(".")[0] for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:  # relative: inside ecode.schedulers
                    continue
                roots = [node.module.split(".")[0]]
            else:
                continue
            for root in roots:
                assert root == "numpy" or root in sys.stdlib_module_names, (path.name, root)


def test_exports():
    assert set(schedulers.__all__) == {
        "Trial",
        "Scheduler",
        "RandomSearch",
        "HyperBand",
        "ECoDe",
        "hyperband_brackets",
        "total_resource",
        "steps_per_unit",
        "NLimb",
        "Transform2ActDesign",
        "DesignDistributionSearch",
        "Coadaptation",
        "particle_swarm",
    }


@pytest.mark.parametrize("cls", [RandomSearch, HyperBand, ECoDe])
def test_ask_rung_gives_the_same_trials_as_asking_one_by_one(cls):
    space = SimpleNamespace(names=("x", "y"), low=(0.0, -1.0), high=(1.0, 1.0))
    one_by_one, by_rung = cls(space, max_resource=9, eta=3, seed=5), cls(space, max_resource=9, eta=3, seed=5)
    asked = []
    while (trial := one_by_one.ask()) is not None:
        asked.append(trial)
        one_by_one.tell(trial, -abs(trial.design[0] - 0.3))
    rungs = []
    while rung := by_rung.ask_rung():
        assert len({(t.bracket, t.rung, t.resource) for t in rung}) == 1
        rungs.append(rung)
        for trial in rung:
            by_rung.tell(trial, -abs(trial.design[0] - 0.3))
    assert [t for rung in rungs for t in rung] == asked
    assert by_rung.ask_rung() == [] and by_rung.finished
    assert by_rung.best() == one_by_one.best()
