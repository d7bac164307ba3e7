"""What a batch returns: :class:`PlanOutcome` per plan, :class:`BatchResult`, the summary columns."""

import warnings
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class PlanOutcome:
    """What happened to one plan in a batch run.

    ``status`` is ``"done"`` (computed now), ``"skipped"`` (complete from an
    earlier run), ``"failed"`` (recorded with ``error_kind`` and
    ``error_message``), ``"refused"`` (estimate above every worker's memory)
    ``"cancelled"`` (the batch was stopped first) or ``"pending"`` (not run:
    ``retry_failed`` runs only failures).  ``seconds`` is the
    task's run time on its worker (``cpu_seconds`` its CPU time: less than
    ``seconds`` when other processes compete for the cores); ``peak_memory``
    the worker process's peak
    resident memory in bytes after the task.  ``warnings`` are what the
    hotspots job said about the input (events without a CRS assumed in the
    rooms' coordinates, events outside every room, reprojection).
    """

    plan_id: str
    building: str
    floor: str
    path: str
    status: str
    output: "str | None" = None
    hotspots: "str | None" = None
    rooms: "int | None" = None
    doors: "int | None" = None
    free_area: "float | None" = None
    crs: "str | None" = None
    seconds: "float | None" = None
    cpu_seconds: "float | None" = None
    estimate: "int | None" = None
    worker: "str | None" = None
    peak_memory: "int | None" = None
    error_kind: "str | None" = None
    error_message: "str | None" = None
    finished: "str | None" = None
    warnings: tuple = ()


SUMMARY_COLUMNS = ("plan", "building", "floor", "status", "rooms", "doors", "free_area", "seconds",
                   "error_kind", "error_message", "output")


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Result of :func:`run_batch`.

    Attributes
    ----------
    output : pathlib.Path
        The output folder.
    outcomes : tuple of PlanOutcome
        One per plan, in manifest order.
    seconds : float
        Wall time of the run.
    workers : int
        Workers of the cluster (0 if nothing had to be computed).
    dashboard : str
        Dask dashboard link ("" if none).
    merged : pathlib.Path or None
        The portfolio GeoPackage, if merged.
    """

    output: Path
    outcomes: tuple
    seconds: float
    workers: int
    dashboard: str = ""
    merged: "Path | None" = None

    def count(self, status):
        """Number of plans with this status."""
        return sum(o.status == status for o in self.outcomes)

    @property
    def failed(self):
        """Outcomes of plans that failed or were refused."""
        return tuple(o for o in self.outcomes if o.status in ("failed", "refused"))

    @property
    def ok(self):
        """True if every plan is complete (done or skipped)."""
        return all(o.status in ("done", "skipped") for o in self.outcomes)

    def summary(self):
        """The summary table as a pandas DataFrame (columns :data:`SUMMARY_COLUMNS`)."""
        import pandas as pd
        return pd.DataFrame([_summary_row(o) for o in self.outcomes], columns=list(SUMMARY_COLUMNS))

    def __repr__(self):
        counts = ", ".join(f"{s} {self.count(s)}" for s in ("done", "skipped", "failed", "refused",
                                                             "cancelled") if self.count(s))
        return f"BatchResult({len(self.outcomes)} plans: {counts}; {self.seconds:.1f} s, output={str(self.output)!r})"


def _summary_row(o):
    return {"plan": o.plan_id, "building": o.building, "floor": o.floor, "status": o.status,
            "rooms": o.rooms, "doors": o.doors, "free_area": o.free_area, "seconds": o.seconds,
            "error_kind": o.error_kind, "error_message": o.error_message, "output": o.output}


class BatchWarning(UserWarning):
    """Something about a batch the analyst should know (a plan left out of the merge)."""
