"""Merging the per-plan outputs into one portfolio GeoPackage: :func:`merge_outputs`."""

import os
import warnings
from pathlib import Path

from .. import io
from ..errors import ArgumentError, FormatError, InputFileError, OutputPathError
from .plans import _slug
from .records import _output_problem, read_records
from .results import BatchWarning, SUMMARY_COLUMNS


def _crs_key(crs):
    if crs is None:
        return "nocrs"
    try:
        epsg = crs.to_epsg()
    except Exception:
        epsg = None
    if epsg:
        return f"epsg{epsg}"
    name = getattr(crs, "name", "") or "crs"
    return _slug(name.lower()).replace(".", "_")[:40]  # a layer name: no dots


def merge_outputs(output, path, *, target_crs=None):
    """Merge the per-plan GeoPackages of a batch into one portfolio GeoPackage.

    Parameters
    ----------
    output : str or os.PathLike
        The batch output folder (its ``records/`` say which plans are done).
    path : str or os.PathLike
        The portfolio ``.gpkg`` (replaced atomically).
    target_crs : str, optional
        Reproject every plan to this CRS (anything pyproj accepts).  Plans
        without a real CRS (local frames) cannot be reprojected and keep a
        group of their own.

    Returns
    -------
    pathlib.Path

    Notes
    -----
    Layers ``rooms`` and ``doors`` hold every done plan with the fields
    ``plan``, ``building``, ``floor`` first, then the fields of ``indoortopo
    rooms``.  With plans in several CRSs (and no ``target_crs``) there is one
    pair per CRS: ``rooms_epsg25832``, ``doors_epsg25832``, ...  The
    attribute table ``summary`` has one row per plan of the records
    (:data:`SUMMARY_COLUMNS`, ``error_kind``/``error_message`` of failures).

    A done plan whose output is missing, unreadable or not what the batch
    wrote (its size or SHA-256 differs from the record) is left out, with
    ``status`` ``failed`` and ``error_kind`` ``BrokenOutput`` in the summary,
    and a :class:`BatchWarning` names it; the other plans are merged.
    """
    import geopandas as gpd
    import pandas as pd

    out = Path(os.fspath(output)).expanduser()
    p = io.check_output_path(path, "vector")
    if io.vector_driver(p) != "GPKG":
        raise OutputPathError(f"the portfolio {p} must be a .gpkg file (it has a summary table)")
    records = read_records(out)
    if not records:
        raise InputFileError(f"{out} has no batch records (records/*.json); run the batch first")
    target = None
    if target_crs is not None:
        from pyproj import CRS
        try:
            target = CRS.from_user_input(target_crs)
        except Exception as exc:
            raise ArgumentError(f"target_crs {target_crs!r} is not a CRS: {exc}") from None
    groups = {}
    summary = []
    broken = []
    for plan_id in sorted(records):
        rec = records[plan_id]
        row = {"plan": plan_id, "building": rec.get("building", ""),
               "floor": rec.get("floor", ""), "status": rec.get("status"),
               "rooms": rec.get("rooms"), "doors": rec.get("doors"),
               "free_area": rec.get("free_area"), "seconds": rec.get("seconds"),
               "error_kind": rec.get("error_kind"), "error_message": rec.get("error_message"),
               "output": rec.get("output")}
        summary.append(row)
        if rec.get("status") != "done" or not rec.get("output"):
            continue
        # (a record of an older indoortopo has no checksums: its output is read as it is)
        why = _output_problem(rec) if "outputs" in rec else None
        frames = {}
        if why is None:
            try:
                for key in ("rooms", "doors"):
                    frames[key] = io.read_vector(rec["output"], layer=key, what="plan output")
            except (FormatError, InputFileError) as exc:
                why = str(exc)
        if why is not None:  # one bad plan is left out and reported; the rest is merged
            row.update(status="failed", error_kind="BrokenOutput",
                       error_message=f"left out of the merge: {why}; rerun the batch to compute it again")
            broken.append(f"{plan_id}: {why}")
            continue
        for key, gdf in frames.items():
            crs = gdf.crs
            if target is not None and crs is not None and (crs.is_projected or crs.is_geographic):
                gdf = gdf.to_crs(target)
            gdf.insert(0, "floor", str(rec.get("floor", "")))
            gdf.insert(0, "building", str(rec.get("building", "")))
            gdf.insert(0, "plan", plan_id)
            groups.setdefault(_crs_key(gdf.crs), {}).setdefault(key, []).append(gdf)
    layers = {}
    single = len(groups) == 1
    for gkey, by_layer in groups.items():
        for key, frames in by_layer.items():
            crs = frames[0].crs
            merged = gpd.GeoDataFrame(pd.concat(frames, ignore_index=True), geometry=frames[0].geometry.name,
                                      crs=crs)
            layers[key if single else f"{key}_{gkey}"] = merged
    if not layers:
        # no plan done: an empty rooms layer, so the GeoPackage has its metadata tables
        layers["rooms"] = gpd.GeoDataFrame({"plan": []}, geometry=[], crs=None)
    table = pd.DataFrame(summary, columns=list(SUMMARY_COLUMNS))
    io.write_layers(p, layers, tables={"summary": table},
                    descriptions={"summary": "indoortopo batch summary: one row per plan"})
    if broken:
        warnings.warn(f"{len(broken)} plan(s) left out of the merged portfolio {p.name} (their outputs "
                      f"are not what the batch wrote; rerun the batch to compute them again): "
                      + "; ".join(broken), BatchWarning, stacklevel=2)
    return p
