"""The plans of a portfolio: :class:`PlanSpec`, manifests (:func:`read_manifest`), plan folders.

The manifest *format* (CSV/YAML rows) is read by :func:`indoortopo.io.read_manifest_rows`;
this module gives the rows their meaning (columns, defaults, plan ids, relative paths).
"""

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

from .. import io
from ..errors import ArgumentError, InputFileError


MANIFEST_COLUMNS = ("path", "building", "floor", "id", "pixel_size", "band", "free_threshold",
                    "invert", "method", "events", "events_layer")
"""Columns a manifest may have (only ``path`` is required)."""


PLAN_SUFFIXES = (".tif", ".tiff", ".png", ".jpg", ".jpeg", ".bmp", ".gif", ".pgm", ".yaml",
                 ".yml", ".map")
"""File suffixes that :func:`plans_from_folder` takes as floor plans."""


_READING = ("pixel_size", "band", "free_threshold", "invert")


@dataclass(frozen=True)
class PlanSpec:
    """One floor plan of a portfolio and how to read and process it.

    Attributes
    ----------
    plan_id : str
        Unique name of the plan in the batch (file names of its outputs):
        letters, digits, ``_``, ``-`` and ``.``.
    path : str
        Plan file (absolute) or ``http(s)://`` URL.
    building, floor : str
        Attributes carried into the merged portfolio.
    pixel_size, band, free_threshold, invert
        Reading options, as for :func:`indoortopo.io.read_floorplan`.
    method : str
        Room method (:data:`indoortopo.topology.rooms.METHODS`).
    events : str or None
        Point layer of events for the hotspots job.
    events_layer : str or None
        Layer of a multi-layer events file.
    """

    plan_id: str
    path: str
    building: str = ""
    floor: str = ""
    pixel_size: "float | None" = None
    band: "int | None" = None
    free_threshold: "float | None" = None
    invert: bool = False
    method: str = "merge"
    events: "str | None" = None
    events_layer: "str | None" = None

    @property
    def is_url(self):
        return _is_url(self.path)


def _is_url(path):
    return str(path).lower().startswith(("http://", "https://"))


_ID_BAD = re.compile(r"[^A-Za-z0-9_.-]+")


def _slug(text):
    s = _ID_BAD.sub("_", str(text)).strip("._")
    return s or "plan"


def _as_float(v, name, where):
    if io.blank_cell(v):
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ArgumentError(f"{where}: {name} must be a number, got {io.short_repr(v)}") from None
    if not math.isfinite(x):
        raise ArgumentError(f"{where}: {name} must be a finite number, got {io.short_repr(v)}")
    if x <= 0 and name == "pixel_size":
        raise ArgumentError(f"{where}: {name} must be a positive number, got {io.short_repr(v)}")
    return x


def _as_int(v, name, where):
    if io.blank_cell(v):
        return None
    try:
        f = float(v)
    except (TypeError, ValueError):
        f = float("nan")
    if not f.is_integer() or isinstance(v, bool):
        raise ArgumentError(f"{where}: {name} must be an integer, got {io.short_repr(v)}")
    return int(f)


def _as_bool(v, name, where):
    if io.blank_cell(v):
        return None
    if isinstance(v, bool):
        return v
    s = str(v).strip().lower()
    if s in ("1", "true", "yes", "y", "t"):
        return True
    if s in ("0", "false", "no", "n", "f"):
        return False
    raise ArgumentError(f"{where}: {name} must be true/false (or 1/0, yes/no), got {io.short_repr(v)}")


def _resolve(path, base):
    if io.blank_cell(path):
        return None
    s = str(path).strip()
    if _is_url(s):
        return s
    p = Path(s).expanduser()
    if not p.is_absolute():
        p = Path(base) / p
    return str(p.resolve())


def _spec(row, base, defaults, where):
    row = {str(k).strip().lower(): v for k, v in row.items() if k is not None}
    unknown = sorted(set(row) - set(MANIFEST_COLUMNS))
    if unknown:
        raise ArgumentError(f"{where}: unknown column(s) {', '.join(unknown)}; the columns are "
                            f"{', '.join(MANIFEST_COLUMNS)}")
    merged = dict(defaults)
    for k, v in row.items():
        if not io.blank_cell(v):
            merged[k] = v
    path = _resolve(merged.get("path"), base)
    if path is None:
        raise ArgumentError(f"{where}: the plan path is empty; every row needs a 'path'")
    building = "" if io.blank_cell(merged.get("building")) else str(merged["building"]).strip()
    floor = "" if io.blank_cell(merged.get("floor")) else str(merged["floor"]).strip()
    if not io.blank_cell(merged.get("id")):
        plan_id = _slug(merged["id"])
    else:
        stem = Path(path.split("?")[0]).stem
        parts = [p for p in (building, floor) if p]
        plan_id = _slug("_".join(parts) if parts else stem)
    invert = _as_bool(merged.get("invert"), "invert", where)
    method = "merge" if io.blank_cell(merged.get("method")) else str(merged["method"]).strip()
    from ..topology.rooms import METHODS  # lazy: rooms loads its numba kernels; reading a manifest does not need them
    if method not in METHODS:
        raise ArgumentError(f"{where}: method must be one of {', '.join(map(repr, METHODS))}, "
                            f"got {io.short_repr(method)}")
    return PlanSpec(
        plan_id=plan_id, path=path, building=building, floor=floor,
        pixel_size=_as_float(merged.get("pixel_size"), "pixel_size", where),
        band=_as_int(merged.get("band"), "band", where),
        free_threshold=_as_float(merged.get("free_threshold"), "free_threshold", where),
        invert=bool(invert), method=method,
        events=_resolve(merged.get("events"), base),
        events_layer=None if io.blank_cell(merged.get("events_layer")) else str(merged["events_layer"]),
    )


def _unique(specs, source):
    seen = {}
    for s in specs:
        if s.plan_id in seen:
            raise ArgumentError(
                f"{source}: two plans get the id {s.plan_id!r} ({seen[s.plan_id]} and {s.path}); "
                "give each row a distinct 'id' (or distinct building/floor)")
        seen[s.plan_id] = s.path
    if not specs:
        raise ArgumentError(f"{source} lists no plan")
    return tuple(specs)


def read_manifest(path, **defaults):
    """Read the plans of a CSV or YAML manifest.

    Parameters
    ----------
    path : str or os.PathLike
        ``.csv`` with a header row, or ``.yaml``/``.yml`` holding a list of
        mappings or a mapping ``{"defaults": {...}, "plans": [...]}``.
        Columns / keys: :data:`MANIFEST_COLUMNS`; only ``path`` is needed.
        Relative paths are relative to the manifest's folder.
    **defaults
        Values for empty cells (e.g. ``pixel_size=0.05``), overridden by the
        manifest's own ``defaults`` and by each row.

    Returns
    -------
    tuple of PlanSpec

    Raises
    ------
    InputFileError
        The manifest does not exist.
    FormatError
        Not CSV/YAML, or malformed.
    ArgumentError
        Unknown column, bad value, duplicate plan id, no plan.

    Notes
    -----
    The plan id is the ``id`` column, else ``<building>_<floor>``, else the
    file stem, with characters other than letters, digits, ``_``, ``-`` and
    ``.`` replaced by ``_``.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "m.csv").write_text("path,building,floor,pixel_size\\nf1.png,HQ,1,0.05\\n")
    >>> [(s.plan_id, s.building, s.floor, s.pixel_size) for s in read_manifest(d / "m.csv")]
    [('HQ_1', 'HQ', '1', 0.05)]
    """
    base, from_file, rows = io.read_manifest_rows(path, columns=MANIFEST_COLUMNS)
    p = Path(os.fspath(path)).expanduser()
    defaults = {**defaults, **from_file}
    bad = sorted(set(k.lower() for k in defaults) - set(MANIFEST_COLUMNS))
    if bad:
        raise ArgumentError(f"unknown default(s) {', '.join(bad)}; use {', '.join(MANIFEST_COLUMNS)}")
    return _unique([_spec(row, base, defaults, where) for where, row in rows], f"manifest {p}")


def plans_from_folder(folder, **defaults):
    """Every floor plan file (:data:`PLAN_SUFFIXES`) directly in ``folder``, sorted by name.

    ``building`` defaults to the folder's name and ``floor`` to the file
    stem; the plan id is the file stem.  A ROS ``.yaml`` takes its image
    with it: images named by a YAML of the folder are not listed separately.

    Returns
    -------
    tuple of PlanSpec
    """
    p = Path(os.fspath(folder)).expanduser()
    if not p.is_dir():
        raise InputFileError(f"plan folder {p} does not exist (or is not a folder)")
    p = p.resolve()  # the plan paths below are made relative to it again by _spec
    files = sorted(f for f in p.iterdir() if f.is_file() and f.suffix.lower() in PLAN_SUFFIXES)
    named = set()
    for f in files:
        if f.suffix.lower() in (".yaml", ".yml"):
            try:
                image = io.ros_map_image(f)
                if image is not None:
                    named.add(image.resolve())
            except Exception:  # a broken YAML fails in its own task
                pass
    rows = [{"path": str(f), "id": f.stem, "floor": f.stem} for f in files if f.resolve() not in named]
    defaults = {"building": p.resolve().name, **defaults}
    return _unique([_spec(r, p, defaults, f"plan {r['path']}") for r in rows], f"plan folder {p}")


def load_plans(plans, **defaults):
    """Plans from a manifest path, a folder, or a sequence of :class:`PlanSpec`."""
    if isinstance(plans, (str, os.PathLike)):
        p = Path(os.fspath(plans)).expanduser()
        if p.is_dir():
            return plans_from_folder(p, **defaults)
        return read_manifest(p, **defaults)
    try:
        specs = list(plans)
    except TypeError:
        raise ArgumentError(f"plans must be a manifest path, a folder or PlanSpecs, got {plans!r}") from None
    if not all(isinstance(s, PlanSpec) for s in specs):
        raise ArgumentError("plans must be PlanSpec objects (or a manifest path / folder)")
    return _unique(specs, "plans")
