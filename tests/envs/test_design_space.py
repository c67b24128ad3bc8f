import pytest
import torch

from ecode.envs import DesignParameter, DesignSpace


@pytest.fixture
def space():
    return DesignSpace(
        [
            DesignParameter("a", 0.1, 3.0, 0.5),
            DesignParameter("b", -2.0, 2.0, 0.0),
        ],
        name="x",
    )


def test_properties(space):
    assert space.names == ("a", "b")
    assert space.dim == 2 and len(space) == 2
    assert space.low == (0.1, -2.0)
    assert space.high == (3.0, 2.0)
    assert space.default == (0.5, 0.0)
    assert all(isinstance(v, float) for v in space.low + space.high + space.default)
    assert "x" in repr(space) and "a=[0.1, 3.0]" in repr(space)


def test_normalize_endpoints_and_round_trip(space):
    ends = space.normalize(torch.tensor([[0.1, -2.0], [3.0, 2.0]]))
    assert ends.dtype == torch.float32
    torch.testing.assert_close(ends, torch.tensor([[-1.0, -1.0], [1.0, 1.0]]))
    theta = space.sample(64, generator=torch.Generator().manual_seed(0)).reshape(4, 16, 2)
    x = space.normalize(theta)
    assert x.shape == (4, 16, 2) and x.abs().max() <= 1.0
    torch.testing.assert_close(space.denormalize(x), theta)
    torch.testing.assert_close(space.denormalize([1.0, -1.0]), torch.tensor([3.0, -2.0]))
    # sequences are accepted
    torch.testing.assert_close(space.normalize([1.55, 0.0]), torch.tensor([0.0, 0.0]))


def test_sample_in_box_and_reproducible(space):
    s = space.sample(1000, generator=torch.Generator().manual_seed(1))
    assert s.shape == (1000, 2) and s.dtype == torch.float32
    assert (s >= torch.tensor(space.low)).all() and (s <= torch.tensor(space.high)).all()
    s2 = space.sample(1000, generator=torch.Generator().manual_seed(1))
    assert torch.equal(s, s2)
    assert not torch.equal(s, space.sample(1000, generator=torch.Generator().manual_seed(2)))
    space.validate(s)


def test_validate(space):
    out = space.validate([[0.5, 1.0], [3.0, -2.0]])
    assert out.dtype == torch.float32 and out.shape == (2, 2)
    # a float32 copy of a bound is inside the box
    DesignSpace([DesignParameter("c", 0.0, 0.3, 0.1)]).validate(torch.tensor([0.3]))
    with pytest.raises(ValueError, match=r"design has 3 values but space 'x' expects 2: \(a, b\)"):
        space.validate([0.5, 0.0, 1.0])
    with pytest.raises(ValueError, match=r"design parameter 'b' = 2\.5 is outside \[-2\.0, 2\.0\]"):
        space.validate([[0.5, 0.0], [0.5, 2.5]])
    with pytest.raises(ValueError, match="'a'"):
        space.validate([float("nan"), 0.0])
    with pytest.raises(ValueError, match="expects 2"):
        space.normalize([0.5])


def test_as_dict(space):
    assert space.as_dict([0.5, 1.0]) == {"a": 0.5, "b": 1.0}
    with pytest.raises(ValueError, match="one design"):
        space.as_dict([[0.5, 1.0]])


def test_parameter_errors():
    with pytest.raises(ValueError, match="design parameter 'p': low 3.0 must be smaller than high 1.0"):
        DesignParameter("p", 3.0, 1.0, 2.0)
    with pytest.raises(ValueError, match=r"design parameter 'pole_length': default 5.0 is outside \[0.1, 3.0\]"):
        DesignParameter("pole_length", 0.1, 3.0, 5.0)
    with pytest.raises(ValueError, match="not finite"):
        DesignParameter("p", 0.0, float("inf"), 0.0)
    with pytest.raises(ValueError, match="duplicate"):
        DesignSpace([DesignParameter("p", 0, 1, 0), DesignParameter("p", 0, 2, 1)])
    with pytest.raises(ValueError, match="empty"):
        DesignSpace([])


def test_from_dict():
    space = DesignSpace.from_dict({"a": {"low": 0.1, "high": 3, "default": 0.5}, "b": {"low": 0, "high": 2}}, name="y")
    assert space.names == ("a", "b") and space.default == (0.5, 1.0) and space.name == "y"
    assert DesignSpace.from_dict(space.to_dict(), name="y") == space
    with pytest.raises(ValueError, match="unknown keys"):
        DesignSpace.from_dict({"a": {"low": 0, "high": 1, "hgih": 2}})
    with pytest.raises(ValueError, match="missing"):
        DesignSpace.from_dict({"a": {"low": 0}})
    with pytest.raises(ValueError, match="default 7.0 is outside"):
        DesignSpace.from_dict({"a": {"low": 0, "high": 1, "default": 7}})
