"""The error a design raises when it cannot be simulated."""

from __future__ import annotations

from collections.abc import Mapping

__all__ = ["DesignFailure"]


class DesignFailure(RuntimeError):
    """A design that cannot be simulated: it failed to compile, or its physics blew up.

    Raised by design-conditioned envs from construction (the model of a
    design does not compile) or from ``step``/``reset`` (non-finite state or
    observation, or a MuJoCo instability warning). A trainer catches it and
    scores the trial as a failure; the env that raised it should be
    discarded.

    Args:
        env_name (str): the env (robot) name, e.g. ``"hopper"``.
        design (mapping or sequence): the design, own units; a mapping
            ``{parameter: value}`` reads best in the message.
        reason (str): what happened.
        sub_env (int, optional): index of the sub-env that failed, when one did
            (a batched env with one design per group of sub-envs can map it
            back to its design; ``design`` is that sub-env's design).

    Attributes:
        env_name (str): as given.
        design (dict or tuple): the design, ``{name: value}`` or a tuple.
        reason (str): as given.
        sub_env (int or None): as given.

    Examples:
        >>> err = DesignFailure("hopper", {"leg_length": 0.25, "foot_length": 4.0},
        ...                     "sub-env 0 at step 3: MuJoCo warning mjWARN_BADQACC")
        >>> isinstance(err, RuntimeError)
        True
        >>> print(err)
        hopper: design {leg_length=0.25, foot_length=4} failed: sub-env 0 at step 3: MuJoCo warning mjWARN_BADQACC
    """

    def __init__(self, env_name: str, design, reason: str, sub_env: int | None = None) -> None:
        self.env_name = env_name
        self.sub_env = None if sub_env is None else int(sub_env)
        if isinstance(design, Mapping):
            self.design = {str(k): float(v) for k, v in design.items()}
            shown = ", ".join(f"{k}={v:.6g}" for k, v in self.design.items())
        else:
            self.design = tuple(float(v) for v in design)
            shown = ", ".join(f"{v:.6g}" for v in self.design)
        self.reason = reason
        super().__init__(f"{env_name}: design {{{shown}}} failed: {reason}")

    def __reduce__(self):
        # keeps the three fields when pickled (e.g. sent back by a worker process)
        return type(self), (self.env_name, self.design, self.reason, self.sub_env)
