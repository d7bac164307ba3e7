"""Per-plan records (``records/<plan>.json``) and checksums: what lets a rerun skip finished plans."""

import datetime as _dt
import hashlib
import json
import os
from collections.abc import Mapping
from dataclasses import asdict
from pathlib import Path

from .. import __version__, io
from .plans import _READING
from .results import PlanOutcome


_RECORD_VERSION = 2


def file_checksum(path):
    """SHA-256 hex digest of a file (read in 1 MiB chunks); see :func:`indoortopo.io.file_checksum`."""
    return io.file_checksum(path)


def _input_checksum(path):
    """Checksum of a plan; a ROS YAML includes its image."""
    p = Path(path)
    digest = file_checksum(p)
    if p.suffix.lower() in (".yaml", ".yml"):
        try:
            image = io.ros_map_image(p)
            digest = hashlib.sha256((digest + file_checksum(image)).encode()).hexdigest()
        except Exception:
            pass
    return digest


def _options(spec, hotspot_options):
    """The options that decide a plan's outputs (compared on resume)."""
    opts = {k: getattr(spec, k) for k in _READING}
    opts.update(method=spec.method, events=spec.events, events_layer=spec.events_layer,
                indoortopo=__version__)
    if spec.events:
        opts["hotspots"] = dict(sorted(hotspot_options.items()))
    return json.loads(json.dumps(opts))


def _record_path(out, plan_id):
    return Path(out) / "records" / f"{plan_id}.json"


def _read_record(out, plan_id):
    try:
        return io.read_json(_record_path(out, plan_id), what="batch record")
    except (OSError, ValueError):  # missing or unreadable: the plan runs again
        return None


def read_records(output):
    """All per-plan records of an output folder, as ``{plan_id: dict}``."""
    folder = Path(os.fspath(output)) / "records"
    out = {}
    if folder.is_dir():
        for p in sorted(folder.glob("*.json")):
            try:
                out[p.stem] = io.read_json(p, what="batch record")
            except (OSError, ValueError):
                continue
    return out


def _now():
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="microseconds")


def _outcome_from_record(spec, rec, status):
    return PlanOutcome(
        plan_id=spec.plan_id, building=spec.building, floor=spec.floor, path=spec.path,
        status=status, output=rec.get("output"), hotspots=rec.get("hotspots"),
        rooms=rec.get("rooms"), doors=rec.get("doors"), free_area=rec.get("free_area"),
        crs=rec.get("crs"), seconds=rec.get("seconds"), cpu_seconds=rec.get("cpu_seconds"),
        estimate=rec.get("estimate"),
        worker=rec.get("worker"), peak_memory=rec.get("peak_memory"),
        error_kind=rec.get("error_kind"), error_message=rec.get("error_message"),
        finished=rec.get("finished"), warnings=tuple(str(w) for w in rec.get("warnings") or ()))


def _record(spec, outcome, checksum, events_checksum, options, outputs=None):
    rec = {"version": _RECORD_VERSION, "plan": spec.plan_id, "path": spec.path,
           "building": spec.building, "floor": spec.floor, "input_sha256": checksum,
           "events_sha256": events_checksum, "options": options}
    rec.update({k: v for k, v in asdict(outcome).items()
                if k not in ("plan_id", "building", "floor", "path")})
    if outputs is not None:
        rec["outputs"] = outputs
    return rec


def _write_record(out, spec, outcome, checksum, events_checksum, options, outputs=None):
    io.write_json(_record_path(out, spec.plan_id),
               _record(spec, outcome, checksum, events_checksum, options, outputs))


def _fingerprints(files):
    """``{path: {"size": bytes, "sha256": hex}}`` of written outputs (kept in the record)."""
    return {str(f): {"size": Path(f).stat().st_size, "sha256": io.file_checksum(f)} for f in files}


def _output_problem(rec):
    """Why the outputs of a ``done`` record cannot be trusted, or None when they are as written.

    Every output must exist with the size and SHA-256 recorded at completion
    (a truncated, emptied, replaced or deleted GeoPackage is caught).
    """
    outputs = rec.get("outputs")
    if not isinstance(outputs, Mapping) or not outputs or rec.get("output") not in outputs:
        return "its record holds no checksum of the output (written by an older indoortopo)"
    for path, want in outputs.items():
        f = Path(path)
        if not f.is_file():
            return f"its output {f} is missing"
        if not isinstance(want, Mapping):
            return f"its record of {f.name} is malformed"
        size = f.stat().st_size
        if size != want.get("size"):
            return f"its output {f} has {size} bytes, {want.get('size')} when it was written"
        if io.file_checksum(f) != want.get("sha256"):
            return f"its output {f} changed since it was written (SHA-256 differs)"
    return None


def _complete(rec, options, checksum, events_checksum):
    """(complete, why not): a ``done`` record of the same input and options whose outputs are intact."""
    if not (rec is not None and rec.get("status") == "done" and rec.get("options") == options
            and (checksum is None or rec.get("input_sha256") == checksum)
            and rec.get("events_sha256") == events_checksum and rec.get("output")):
        return False, None
    why = _output_problem(rec)
    return why is None, why
