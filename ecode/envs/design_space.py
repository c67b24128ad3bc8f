"""Boxes of physical design parameters (the ``θ`` that ECoDe searches over)."""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass

import torch

__all__ = ["DesignParameter", "DesignSpace"]

_DICT_KEYS = ("low", "high", "default")


@dataclass(frozen=True)
class DesignParameter:
    """One scalar design parameter with its bounds, in its own units.

    Args:
        name (str): parameter name, e.g. ``"pole_length"``.
        low (float): smallest allowed value.
        high (float): largest allowed value; must be larger than ``low``.
        default (float): nominal value, inside ``[low, high]``.

    Examples:
        >>> p = DesignParameter("pole_length", low=0.1, high=3.0, default=0.5)
        >>> p.high
        3.0
    """

    name: str
    low: float
    high: float
    default: float

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"design parameter name {self.name!r} is invalid: must be a non-empty string")
        for field in _DICT_KEYS:
            value = getattr(self, field)
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"design parameter {self.name!r}: {field} {value!r} is not a number") from None
            if not math.isfinite(value):
                raise ValueError(f"design parameter {self.name!r}: {field} {value} is not finite")
            object.__setattr__(self, field, value)
        if not self.low < self.high:
            raise ValueError(f"design parameter {self.name!r}: low {self.low} must be smaller than high {self.high}")
        if not self.low <= self.default <= self.high:
            raise ValueError(
                f"design parameter {self.name!r}: default {self.default} is outside [{self.low}, {self.high}]"
            )


class DesignSpace:
    """An axis-aligned box of design parameters.

    Designs are tensors whose last dimension holds one value per parameter, in
    the order of :attr:`names`, in the parameters' own units (metres,
    kilograms...). Any leading batch dimensions are allowed.

    Args:
        parameters (sequence of DesignParameter): the parameters, in order. Names
            must be unique and there must be at least one.

    Keyword Args:
        name (str, optional): a label used in error messages and ``repr``
            (e.g. the env name). Defaults to ``None``.

    Examples:
        >>> space = DesignSpace.from_dict(
        ...     {"pole_length": {"low": 0.1, "high": 3.0, "default": 0.5}}, name="cartpole"
        ... )
        >>> space.dim, space.names
        (1, ('pole_length',))
        >>> space.normalize([3.0])
        tensor([1.])
        >>> space.sample(4, generator=torch.Generator().manual_seed(0)).shape
        torch.Size([4, 1])
    """

    def __init__(self, parameters: Sequence[DesignParameter], *, name: str | None = None) -> None:
        parameters = tuple(parameters)
        if not parameters:
            raise ValueError("design space is empty: give at least one DesignParameter")
        for p in parameters:
            if not isinstance(p, DesignParameter):
                raise ValueError(f"design space entry {p!r} is invalid: expected a DesignParameter")
        names = tuple(p.name for p in parameters)
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ValueError(f"design space has duplicate parameter names {duplicates}: names must be unique")
        self._parameters = parameters
        self._name = name
        self._names = names
        self._low = tuple(p.low for p in parameters)
        self._high = tuple(p.high for p in parameters)
        self._default = tuple(p.default for p in parameters)
        # float64 bounds for the affine maps, float32 copies for box checks.
        self._low64 = torch.tensor(self._low, dtype=torch.float64)
        self._high64 = torch.tensor(self._high, dtype=torch.float64)
        self._low32 = self._low64.float()
        self._high32 = self._high64.float()

    @classmethod
    def from_dict(cls, spec: Mapping[str, Mapping[str, float]], *, name: str | None = None) -> DesignSpace:
        """Builds a space from ``{param_name: {"low": .., "high": .., "default": ..}}``.

        ``default`` may be omitted, in which case the middle of the interval is
        used. Any mapping works, including an omegaconf ``DictConfig`` read
        from YAML.

        Args:
            spec (mapping): parameter name -> mapping with keys ``low``, ``high``
                and optionally ``default``. Order is kept.

        Keyword Args:
            name (str, optional): label of the space.
        """
        if not isinstance(spec, Mapping):
            raise ValueError(
                f"design space spec {spec!r} is invalid: expected a mapping {{name: {{low, high, default}}}}"
            )
        parameters = []
        for param_name, bounds in spec.items():
            if not isinstance(bounds, Mapping):
                raise ValueError(
                    f"design parameter {param_name!r}: {bounds!r} is invalid: expected "
                    "a mapping with keys low, high[, default]"
                )
            unknown = sorted(str(k) for k in bounds if k not in _DICT_KEYS)
            if unknown:
                raise ValueError(
                    f"design parameter {param_name!r}: unknown keys {unknown}; allowed: low, high, default"
                )
            missing = [k for k in ("low", "high") if k not in bounds]
            if missing:
                raise ValueError(f"design parameter {param_name!r}: missing {missing}; low and high are required")
            low, high = bounds["low"], bounds["high"]
            default = bounds.get("default")
            if default is None:
                try:
                    default = 0.5 * (float(low) + float(high))
                except (TypeError, ValueError):
                    default = low  # let DesignParameter report the bad number
            parameters.append(DesignParameter(str(param_name), low, high, default))
        return cls(parameters, name=name)

    def to_dict(self) -> dict[str, dict[str, float]]:
        """Inverse of :meth:`from_dict`."""
        return {p.name: {"low": p.low, "high": p.high, "default": p.default} for p in self._parameters}

    # ------------------------------------------------------------------ properties
    @property
    def name(self) -> str | None:
        """Label of the space (may be ``None``)."""
        return self._name

    @property
    def parameters(self) -> tuple[DesignParameter, ...]:
        """The parameters, in order."""
        return self._parameters

    @property
    def names(self) -> tuple[str, ...]:
        """Parameter names, in the order of the design's last dimension."""
        return self._names

    @property
    def dim(self) -> int:
        """Number of parameters."""
        return len(self._parameters)

    @property
    def low(self) -> tuple[float, ...]:
        """Lower bounds, own units."""
        return self._low

    @property
    def high(self) -> tuple[float, ...]:
        """Upper bounds, own units."""
        return self._high

    @property
    def default(self) -> tuple[float, ...]:
        """Default design, own units."""
        return self._default

    def __len__(self) -> int:
        return self.dim

    def __iter__(self) -> Iterator[DesignParameter]:
        return iter(self._parameters)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, DesignSpace):
            return NotImplemented
        return self._parameters == other._parameters and self._name == other._name

    def __hash__(self) -> int:
        return hash((self._parameters, self._name))

    def __repr__(self) -> str:
        params = ", ".join(f"{p.name}=[{p.low}, {p.high}] (default {p.default})" for p in self._parameters)
        label = f"name={self._name!r}, " if self._name is not None else ""
        return f"{type(self).__name__}({label}{params})"

    # ------------------------------------------------------------------ helpers
    def _label(self) -> str:
        return f"space {self._name!r}" if self._name is not None else "the design space"

    def _as_tensor(self, theta, dtype: torch.dtype = torch.float64) -> torch.Tensor:
        """Converts ``theta`` to a ``[..., dim]`` tensor, checking the last dim."""
        if isinstance(theta, torch.Tensor):
            if theta.is_complex() or theta.dtype == torch.bool:
                raise ValueError(f"design dtype {theta.dtype} is invalid: expected real numbers")
            out = theta.to(dtype)
        else:
            try:
                out = torch.as_tensor(theta, dtype=dtype)
            except (TypeError, ValueError, RuntimeError):
                raise ValueError(
                    f"design {theta!r} is invalid: expected a tensor or a sequence of {self.dim} numbers"
                ) from None
        if out.ndim == 0:
            out = out.reshape(1)
        if out.shape[-1] != self.dim:
            raise ValueError(
                f"design has {out.shape[-1]} values but {self._label()} expects {self.dim}: ({', '.join(self._names)})"
            )
        return out

    # ------------------------------------------------------------------ public API
    def validate(self, theta, dtype: torch.dtype = torch.float32) -> torch.Tensor:
        """Checks a design (or a batch of designs) and returns it as a tensor.

        The box test is made in float32, so that a float32 copy of a bound (e.g.
        ``float32(0.3) > 0.3``) is still accepted.

        Args:
            theta (tensor or sequence): shape ``[..., dim]``, own units. A bare
                number is accepted for one-parameter spaces.
            dtype (torch.dtype): the returned tensor's dtype (float64 for physics).

        Returns:
            ``dtype`` tensor of shape ``[..., dim]``.

        Raises:
            ValueError: wrong last-dimension length, or a value outside its
                parameter's ``[low, high]`` (NaN included).
        """
        out = self._as_tensor(theta, dtype)
        if out.numel():
            t32 = out.detach().float().cpu()
            bad = ~((t32 >= self._low32) & (t32 <= self._high32))
            if bad.any():
                flat = bad.reshape(-1, self.dim).any(0).nonzero()
                j = int(flat[0])
                row = bad[..., j].nonzero()[0]
                value = float(out.detach().cpu()[(*row.tolist(), j)])
                p = self._parameters[j]
                raise ValueError(f"design parameter {p.name!r} = {value} is outside [{p.low}, {p.high}]")
        return out

    def sample(self, n: int, generator: torch.Generator | None = None) -> torch.Tensor:
        """Draws ``n`` designs uniformly from the box.

        Args:
            n (int): number of designs.
            generator (torch.Generator, optional): source of randomness; a seeded
                generator makes the draw reproducible.

        Returns:
            float32 tensor of shape ``[n, dim]``, own units.
        """
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise ValueError(f"n={n!r} is invalid: must be an integer >= 0")
        u = torch.rand((n, self.dim), generator=generator, dtype=torch.float64)
        theta = (self._low64 + u * (self._high64 - self._low64)).float()
        # float32 rounding may land one ulp outside the box.
        return torch.minimum(torch.maximum(theta, self._low32), self._high32)

    def normalize(self, theta) -> torch.Tensor:
        """Maps designs from ``[low, high]`` (own units) to ``[-1, 1]``.

        Args:
            theta (tensor or sequence): shape ``[..., dim]``. Values are not
                clipped: a value outside the box maps outside ``[-1, 1]``.

        Returns:
            float32 tensor of shape ``[..., dim]``.
        """
        t = self._as_tensor(theta)
        low, high = self._low64.to(t.device), self._high64.to(t.device)
        return (2.0 * (t - low) / (high - low) - 1.0).float()

    def denormalize(self, x) -> torch.Tensor:
        """Inverse of :meth:`normalize`: maps ``[-1, 1]`` to ``[low, high]``.

        Args:
            x (tensor or sequence): shape ``[..., dim]``.

        Returns:
            float32 tensor of shape ``[..., dim]``, own units.
        """
        t = self._as_tensor(x)
        low, high = self._low64.to(t.device), self._high64.to(t.device)
        return (low + (t + 1.0) * 0.5 * (high - low)).float()

    def as_dict(self, theta) -> dict[str, float]:
        """Names the values of a single design: ``{name: value}``.

        Args:
            theta (tensor or sequence): shape ``[dim]``.
        """
        t = self._as_tensor(theta)
        if t.ndim != 1:
            raise ValueError(
                f"design shape {list(t.shape)} is invalid for as_dict: expected one design of shape [{self.dim}]"
            )
        return {n: float(v) for n, v in zip(self._names, t.tolist())}
