import pytest

from ecode.schedulers import hyperband_brackets, total_resource
from ecode.schedulers.brackets import max_bracket


def test_li_table_m27_eta3():
    assert hyperband_brackets(27, 3) == [
        [(4, 27)],
        [(6, 9), (2, 27)],
        [(12, 3), (4, 9), (1, 27)],
        [(27, 1), (9, 3), (3, 9), (1, 27)],
    ]
    assert hyperband_brackets(27, 3, rounding="li") == hyperband_brackets(27, 3)
    assert total_resource(hyperband_brackets(27, 3)) == 423


def test_paper_table_m27_eta3():
    assert hyperband_brackets(27, 3, rounding="paper_table") == [
        [(1, 27)],
        [(3, 9), (1, 27)],
        [(9, 3), (3, 9), (1, 27)],
        [(27, 1), (9, 3), (3, 9), (1, 27)],
    ]


def test_m243_has_six_brackets():
    # floating log_3(243) is 4.999..., which would drop a bracket
    assert max_bracket(243, 3) == 5
    table = hyperband_brackets(243, 3)
    assert len(table) == 6
    assert table[5][0] == (243, 1)
    assert all(rungs[-1][1] == 243 for rungs in table)


def test_m1_is_one_bracket():
    assert hyperband_brackets(1, 3) == [[(1, 1)]]
    assert hyperband_brackets(1, 2, rounding="paper_table") == [[(1, 1)]]


@pytest.mark.parametrize("m", [1, 2, 5, 26, 27, 28, 80, 81, 100, 243, 1000])
@pytest.mark.parametrize("eta", [2, 3, 4, 5])
@pytest.mark.parametrize("rounding", ["li", "paper_table"])
def test_table_invariants(m, eta, rounding):
    table = hyperband_brackets(m, eta, rounding)
    f_max = len(table) - 1
    assert eta**f_max <= m < eta ** (f_max + 1)
    for f, rungs in enumerate(table):
        assert len(rungs) == f + 1
        for i, (n, r) in enumerate(rungs):
            assert n >= 1 and 1 <= r <= m
            assert r == (m // eta**f) * eta**i
            if i:
                assert n == rungs[i - 1][0] // eta  # promote floor(n_i / eta)


@pytest.mark.parametrize(
    "args, bad",
    [
        ((27, 1), "eta=1"),
        ((27, 0), "eta=0"),
        ((27, 2.0), "eta=2.0"),
        ((27, True), "eta=True"),
        ((0, 3), "max_resource=0"),
        ((-5, 3), "max_resource=-5"),
        ((27.0, 3), "max_resource=27.0"),
        ((27, 3, "nope"), "rounding='nope'"),
    ],
)
def test_bad_inputs(args, bad):
    with pytest.raises(ValueError, match=bad.replace(".", r"\.")) as info:
        hyperband_brackets(*args)
    assert "\n" not in str(info.value)


def test_bad_eta_message():
    with pytest.raises(ValueError) as info:
        hyperband_brackets(27, 1)
    assert str(info.value) == "eta=1 is invalid: eta must be an integer >= 2"
