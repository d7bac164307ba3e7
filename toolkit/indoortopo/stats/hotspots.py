"""Everything at once: :func:`hotspots` (weights, values, Gi*, LISA, global statistics, the grid) and :func:`write_hotspots`."""

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .._validate import Progress
from ..errors import ArgumentError
from ._pysal import esda, libpysal
from .autocorrelation import (
    _check_alpha,
    global_autocorrelation,
    GlobalAutocorrelation,
    local_moran,
    LocalMoran,
)
from .gi import local_gi, LocalGi
from .grid import grid_hotspots
from .inputs import _rooms_frame
from .significance import _check_p_values, _check_stats_options, _resolve_permutations, MAX_AUTO_PERMUTATIONS
from .values import _crs_text, room_values, RoomValues
from .weights import _check_min_neighbours, _describe_weights, parse_weights, room_weights


@dataclass(frozen=True, eq=False)
class HotspotResult:
    """Result of :func:`hotspots`.

    Attributes
    ----------
    layer : geopandas.GeoDataFrame
        The room layer (a copy) with the fields ``value``, ``n_events``
        (events only), ``island``, ``gi_z``, ``gi_p``, ``gi_psim``,
        ``gi_pnorm``, ``gi_bin``, ``lisa_i``, ``lisa_z``, ``lisa_p``,
        ``lisa_q``, ``lisa_cl`` (all names within 10 characters).
    values : RoomValues
    weights : libpysal.weights.W
    gi : LocalGi
    lisa : LocalMoran
    global_stats : GlobalAutocorrelation
    grid : GridHotspots or None
    doors : geopandas.GeoDataFrame or None
        The door lines (for maps), when known.
    parameters : dict
        Method and options used.
    provenance : dict
        Inputs (files, CRS, counts) -- filled by the caller or the CLI.
    """

    layer: object
    values: RoomValues
    weights: object
    gi: LocalGi
    lisa: LocalMoran
    global_stats: GlobalAutocorrelation
    grid: object
    doors: object
    parameters: dict
    provenance: dict

    def significant(self):
        """Rooms that are a Gi* hot/cold spot (|Gi_Bin| >= 2) or a significant LISA class."""
        lay = self.layer
        mask = (lay["gi_bin"].abs() >= 2) | (~lay["lisa_cl"].isin(["ns", "island"]))
        cols = [c for c in ("room_id", "value", "n_events", "gi_z", "gi_p", "gi_bin", "lisa_cl",
                            "lisa_p") if c in lay.columns]
        return pd.DataFrame(lay.loc[mask, cols]).sort_values("gi_z", ascending=False)

    def table(self):
        """The global statistics table (one row per statistic)."""
        return self.global_stats.table()

    def summary(self):
        """A few lines of text for the terminal / the QGIS log."""
        gi, lisa = self.gi, self.lisa
        lines = [
            f"{self.values.n} rooms, values: {self.values.label}",
            f"Gi* hot spots (95 %+): {', '.join(map(str, gi.hot())) or 'none'}; "
            f"cold spots: {', '.join(map(str, gi.cold())) or 'none'}"
            + f" ({gi.p_values} p-values" + (", FDR corrected)" if gi.fdr else ")"),
            "LISA clusters: " + ", ".join(f"{k} {v}" for k, v in lisa.counts().items() if v),
        ]
        lines += self.global_stats.interpretation()
        return lines


def _room_doors(layers, rooms):
    if isinstance(layers, Mapping):
        d = layers.get("doors")
        if d is not None and len(d):
            return d
    return None


def hotspots(rooms, events=None, *, field=None, weight=None, per_area=False, weights="doors",
             adjacency=None, distance=0.5, k=4, transform="r", min_neighbours=None,
             permutations=None, seed=0, fdr=False, alpha=0.05, p_values="normal", grid=None, id_field="room_id",
             provenance=None, progress=None):
    """Room hot spots (Gi*), LISA clusters and global autocorrelation in one call.

    Parameters
    ----------
    rooms : geopandas.GeoDataFrame or Mapping
        Room polygons, or the dict of room layers (``rooms``, ``adjacency``,
        ``doors``) as :func:`indoortopo.topology.vector.room_layers` and
        :func:`read_room_layers` give it.
    events, field, weight, per_area
        The values, as for :func:`room_values`.
    weights : str
        ``doors``, ``walls[:DISTANCE]`` or ``knn:K`` (:func:`parse_weights`).
    adjacency, distance, k, transform, min_neighbours
        As for :func:`room_weights` (``distance``/``k`` in ``weights`` win);
        ``min_neighbours`` (default 2) gives a dead-end room the nearest room
        one more door away as a neighbour too, 0 or 1 keeps plain doors.
    permutations : int, optional
        Permutations of every pseudo p-value.  None (the default): 999, or
        with ``fdr`` enough for the best room to pass the FDR threshold (of
        LISA at ``alpha``, and with ``p_values="permutation"`` of Gi* at 99 %).
    seed, fdr, alpha, p_values
        As for :func:`local_gi`, :func:`local_moran`,
        :func:`global_autocorrelation`; ``p_values`` (``"normal"``, the
        default, or ``"permutation"``) is behind Gi_Bin and the global
        interpretation.
    grid : float, optional
        Also run Gi* on a regular grid of this cell size (map units).
    id_field : str
    provenance : dict, optional
        Input description for the report (files, CRS...).
    progress : callable, optional
        ``progress(fraction, message)``; returning False cancels.

    Returns
    -------
    HotspotResult
        Nothing is written; use :func:`write_hotspots` and
        :func:`indoortopo.stats.report.write_report`.
    """
    prog = Progress(progress)
    layers = rooms
    rooms_gdf, _, _ = _rooms_frame(rooms)
    spec = parse_weights(weights)
    spec = {"distance": distance, "k": k, **spec}
    permutations, seed = _check_stats_options(permutations, seed)
    if permutations == 0:
        raise ArgumentError("permutations must be > 0: the LISA significance comes from "
                            "permutations (999 is usual)")
    alpha = _check_alpha(alpha)
    _check_p_values(p_values)
    min_neighbours = _check_min_neighbours(min_neighbours)
    if grid is not None and events is None:
        raise ArgumentError("grid comparison counts events: it needs events, not a field")
    prog(0.0, "values per room")
    values = room_values(layers, events, field=field, weight=weight, per_area=per_area,
                         id_field=id_field)
    prog(0.1, f"{spec['method']} weights")
    w = room_weights(layers, adjacency=adjacency, transform=transform, id_field=id_field,
                     min_neighbours=min_neighbours, **spec)
    if permutations is None:
        n = sum(1 for i in w.id_order if w.neighbors[i])
        try:
            chosen = [_resolve_permutations(None, n, fdr, what="LISA", levels=(alpha,))[0]]
        except ArgumentError:  # LISA then warns what it cannot reach
            chosen = [MAX_AUTO_PERMUTATIONS]
        if p_values == "permutation":
            chosen.append(_resolve_permutations(None, n, fdr, what="Gi* with permutation p-values",
                                                levels=(0.01, 0.05))[0])
        permutations = max(chosen)
    prog(0.2, f"local Gi* ({permutations} permutations)")
    gi = local_gi(values, w, permutations=permutations, seed=seed, fdr=fdr, p_values=p_values)
    prog(0.45, "local Moran's I (LISA)")
    lisa = local_moran(values, w, permutations=permutations, seed=seed, fdr=fdr, alpha=alpha)
    prog(0.7, "global Moran's I and Geary's C")
    glob = global_autocorrelation(values, w, permutations=permutations, seed=seed, alpha=alpha,
                                  p_values=p_values)
    grid_result = None
    if grid is not None:
        prog(0.8, f"grid comparison ({grid:g} cells)")
        grid_result = grid_hotspots(rooms_gdf, events, grid, weight=weight,
                                    permutations=None if p_values == "permutation" else permutations,
                                    seed=seed, fdr=fdr, p_values=p_values)
    layer = rooms_gdf.copy()
    if id_field not in layer.columns:
        layer.insert(0, id_field, np.asarray(values.ids))
    cols = {"value": np.asarray(values.values)}
    if values.counts is not None:
        cols["n_events"] = np.asarray(values.counts)
    cols.update({
        "island": np.asarray(gi.island).astype(np.int64),
        "gi_z": np.asarray(gi.z), "gi_p": np.asarray(gi.p), "gi_psim": np.asarray(gi.p_sim),
        "gi_pnorm": np.asarray(gi.p_norm), "gi_bin": np.asarray(gi.bin).astype(np.int64),
        "lisa_i": np.asarray(lisa.I), "lisa_z": np.asarray(lisa.z_sim), "lisa_p": np.asarray(lisa.p),
        "lisa_q": np.asarray(lisa.quadrant).astype(str), "lisa_cl": np.asarray(lisa.cluster).astype(str),
    })
    for name, col in cols.items():  # w.id_order is the room layer's order
        layer[name] = col
    geom = layer.geometry.name
    layer = layer[[c for c in layer.columns if c != geom] + [geom]]
    params = {
        "values": values.label, "weights": spec["method"],
        "weights_detail": _describe_weights(w),
        "distance": spec["distance"] if spec["method"] == "walls" else None,
        "k": spec["k"] if spec["method"] == "knn" else None,
        "min_neighbours": None if spec["method"] == "knn" else min_neighbours,
        "transform": str(w.transform).lower(), "permutations": permutations, "seed": seed,
        "fdr": bool(fdr), "alpha": alpha, "p_values": gi.p_values, "grid": grid,
        "esda": esda.__version__, "libpysal": libpysal.__version__,
    }
    prov = dict(provenance or {})
    prov.setdefault("rooms", len(layer))
    prov.setdefault("rooms_crs", _crs_text(rooms_gdf.crs))
    if values.source == "events":
        prov.setdefault("events", values.n_events)
        prov.setdefault("events_inside", values.n_inside)
        prov.setdefault("events_outside", int(len(values.outside)))
        prov.setdefault("events_no_geometry", values.n_no_geometry)
        prov.setdefault("events_crs", values.events_crs)
    prov.setdefault("islands", [int(i) for i in np.asarray(gi.ids)[np.asarray(gi.island)]])
    prov.setdefault("notes", list(values.notes))
    prog(1.0, "statistics done")
    return HotspotResult(layer=layer, values=values, weights=w, gi=gi, lisa=lisa, global_stats=glob,
                         grid=grid_result, doors=_room_doors(layers, rooms_gdf), parameters=params,
                         provenance=prov)


def write_hotspots(result, path, *, table=None, update=True):
    """Write the room layer with the statistics, and the global statistics table.

    Parameters
    ----------
    result : HotspotResult
    path : str or os.PathLike
        ``.gpkg`` (layers ``hotspots`` and, with a grid comparison,
        ``grid``) or ``.shp``/folder (one shapefile per layer, see
        :func:`indoortopo.io.write_layers`).
    table : str or os.PathLike, optional
        Global statistics as CSV; a JSON file with the same name and the
        suffix ``.json`` is written beside it.  Default: ``<path
        stem>_global.csv`` beside ``path`` (``global.csv`` in a folder).
    update : bool, default True
        Passed to :func:`indoortopo.io.write_layers`: keep the other layers of
        an existing GeoPackage; ``False`` replaces a file the caller made.

    Returns
    -------
    list of pathlib.Path
        Every file written.
    """
    from .. import io  # lazy: io loads rasterio; only reading and writing files need it

    p = io.check_output_path(path, "vector")
    if table is None:
        if io.vector_driver(p) == "ESRI Shapefile" and p.suffix.lower() != ".shp":
            table = p.with_name(p.name + "_global.csv")  # beside the folder
        else:
            table = p.with_name(p.stem + "_global.csv")
    table = Path(os.fspath(table))
    if table.suffix.lower() != ".csv":
        raise ArgumentError(f"the statistics table {table} must end in .csv (a .json is written "
                            "beside it)")
    io.check_output_path(table, "text")
    io.check_output_path(table.with_suffix(".json"), "json")
    layers = {"hotspots": result.layer}
    if result.grid is not None:
        layers["grid"] = result.grid.layer
    written = list(io.write_layers(p, layers, update=update))
    written.append(io.write_text(table, result.table().to_csv(index=False)))
    written.append(io.write_json(table.with_suffix(".json"), {
        "global": result.global_stats.as_dict(),
        "interpretation": result.global_stats.interpretation(),
        "hot_spots": [int(i) for i in result.gi.hot()],
        "cold_spots": [int(i) for i in result.gi.cold()],
        "lisa": result.lisa.counts(),
        "parameters": result.parameters,
        "provenance": result.provenance,
    }))
    return written
