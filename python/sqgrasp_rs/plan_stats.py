"""What a plan did, typed: :class:`PlanStats`, built from the core's counts (``_core.PlanStats``)
and the stages timed here, and read back from a plan file's ``"stats"`` object."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from . import _core
from .errors import PlanError

__all__ = ["STAGES", "PlanStats"]

#: Stages in the order the planner runs them (the order of ``PlanStats.stage_seconds``).
STAGES = ("scene", "decompose", "candidates", "screen", "simulate", "refine", "validate")

#: Counts every plan has, and counts only some plans have (``None`` when the plan did not
#: screen, refine, plan greedily or validate).
_COUNTS = ("candidates", "simulated", "touched", "force_closed", "stable")
_OPTIONAL_COUNTS = (
    "screened_out",
    "refine_simulated",
    "refined",
    "levels_planned",
    "validated",
    "held",
    "stable_held",
)
#: The file's ``"rejected"`` object: candidates that never became grasps, by cause.
_REJECTED = ("start_collision", "no_contact")


@dataclass(frozen=True)
class PlanStats:
    """Counts and timings of a plan (an empty plan's are all zero)."""

    #: The strategy's name ("" for a plan not made by the planner).
    strategy: str = ""
    #: The stable ε the plan counted against.
    threshold: float = _core.STABLE_EPSILON
    #: Candidates generated.
    candidates: int = 0
    #: Candidates simulated on the mesh (all of them unless screened).
    simulated: int = 0
    #: Simulated grasps that touched the object.
    touched: int = 0
    #: Candidates whose hand overlapped the object or an obstacle at the start pose.
    start_collision: int = 0
    #: Candidates that closed on nothing.
    no_contact: int = 0
    #: Touched grasps that are force-closed.
    force_closed: int = 0
    #: Touched grasps with ε at or above the threshold.
    stable: int = 0
    #: Candidates dropped by screening (``None`` unless the plan screened).
    screened_out: int | None = None
    #: Simulations run by refinement, not counted in ``simulated`` (``None`` unless refined).
    refine_simulated: int | None = None
    #: Seeds refinement improved, each adding one grasp (``None`` unless refined).
    refined: int | None = None
    #: Levels the greedy strategy planned (``None`` for the other strategies).
    levels_planned: int | None = None
    #: Grasps shake-tested (``None`` unless the plan validated).
    validated: int | None = None
    #: Shake-tested grasps held.
    held: int | None = None
    #: Shake-tested grasps with ε at or above the threshold that were held.
    stable_held: int | None = None
    #: Seconds per stage, in the order of :data:`STAGES`.
    stage_seconds: dict[str, float] = field(default_factory=dict)
    #: Wall-clock seconds of the whole plan (``None`` when not timed).
    seconds: float | None = None
    #: Why the plan holds no stable grasp, in words a user can act on (``None`` when it does).
    reason: str | None = None

    @classmethod
    def from_core(
        cls, core: _core.PlanStats, timings: dict[str, float], seconds: float
    ) -> PlanStats:
        """The core's statistics with the stages timed in Python (``timings``) added to its
        own stage times, and the plan's wall-clock ``seconds``."""
        d = core.to_dict()
        core_seconds = d["stage_seconds"]
        assert isinstance(core_seconds, dict)
        merged = dict(timings)
        for stage, t in core_seconds.items():
            merged[stage] = merged.get(stage, 0.0) + t
        d["stage_seconds"] = {s: merged[s] for s in STAGES if s in merged}
        return cls.from_dict({**d, "seconds": seconds})

    def to_dict(self) -> dict[str, Any]:
        """The statistics as a plan file stores them (plain values; ``None`` counts left out,
        the rejected candidates under ``"rejected"``)."""
        d = {k: v for k, v in asdict(self).items() if v is not None}
        d["rejected"] = {k: d.pop(k) for k in _REJECTED}
        return d

    @classmethod
    def from_dict(cls, d: Any) -> PlanStats:
        """The statistics of a plan file's ``"stats"`` object; :class:`PlanError` for a value
        of the wrong kind. Absent fields take their defaults, and keys this version does not
        know are passed over (the file's version is checked by the reader)."""
        if not isinstance(d, dict):
            raise PlanError(f"stats must be an object, got {type(d).__name__}")
        rejected = d.get("rejected", {})
        if not isinstance(rejected, dict):
            raise PlanError(f"stats: rejected must be an object, got {rejected!r}")
        fields: dict[str, Any] = {k: _count(d, k) for k in _COUNTS if k in d}
        fields |= {k: _count(rejected, k) for k in _REJECTED if k in rejected}
        fields |= {k: _count(d, k) for k in _OPTIONAL_COUNTS if d.get(k) is not None}
        if "strategy" in d:
            fields["strategy"] = _text(d, "strategy")
        if d.get("reason") is not None:
            fields["reason"] = _text(d, "reason")
        if "threshold" in d:
            fields["threshold"] = _real(d, "threshold")
        if d.get("seconds") is not None:
            fields["seconds"] = _real(d, "seconds", least=0.0)
        stages = d.get("stage_seconds", {})
        if not isinstance(stages, dict):
            raise PlanError(f"stats: stage_seconds must be an object, got {stages!r}")
        fields["stage_seconds"] = {str(s): _real(stages, s, least=0.0) for s in stages}
        return cls(**fields)


def _count(d: dict[str, Any], key: str) -> int:
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 0:
        raise PlanError(f"stats: {key} must be a non-negative integer, got {v!r}")
    return int(v)


def _real(d: dict[str, Any], key: str, least: float = -math.inf) -> float:
    v = d[key]
    if not isinstance(v, bool) and isinstance(v, int | float | np.number):
        try:
            x = float(v)
        except OverflowError:
            x = math.nan
        if math.isfinite(x) and x >= least:
            return x
    bound = "" if least == -math.inf else f" >= {least:g}"
    raise PlanError(f"stats: {key} must be a finite number{bound}, got {v!r:.40}")


def _text(d: dict[str, Any], key: str) -> str:
    v = d[key]
    if not isinstance(v, str):
        raise PlanError(f"stats: {key} must be a string, got {v!r}")
    return v
