"""Indoor spatial statistics over rooms: hot spots (Gi*), LISA, Moran's I, Geary's C.

An indoor hot spot is a *room* where many more events (people, detections,
Wi-Fi fixes, incidents) are found than the average room would suggest, among
rooms that are *topologically* close -- joined through a door -- and not a
dense patch of a regular grid.  This module turns a room layer (the
``rooms``/``adjacency`` layers of ``indoortopo rooms``, or any polygon layer)
and a point layer of events into the statistics an analyst needs:

* :func:`room_weights` -- spatial weights between rooms as a
  :class:`libpysal.weights.W`: ``"doors"`` (rooms joined through a door, the
  default), ``"walls"`` (polygons within a distance, i.e. sharing a wall) or
  ``"knn"`` (k nearest room centroids); binary or row-standardised.
* :func:`room_values` -- one value per room: events counted by a spatial join
  (optionally weighted by a field of the points, optionally per m\\ :sup:`2`),
  or a numeric field of the room layer.
* :func:`local_gi` (Getis-Ord Gi*), :func:`local_moran` (LISA) and
  :func:`global_autocorrelation` (Moran's I, Geary's C), computed by esda and
  returned as immutable result objects.
* :func:`hotspots` -- everything at once, with the room layer carrying the
  statistics as fields; :func:`grid_hotspots` -- Gi* on a regular grid over
  the same events, for comparison; :func:`write_hotspots` -- the layer and the
  global statistics table (CSV and JSON).

The HTML report is made by :mod:`indoortopo.stats.report`; hot spots over
all floors of a building by :func:`building_hotspots` (:mod:`.building`).

Modules: :mod:`~.inputs` (room layers and events), :mod:`~.weights`,
:mod:`~.values`, :mod:`~.significance` (permutations, p-values, FDR, Gi_Bin),
:mod:`~.gi` (Gi*), :mod:`~.autocorrelation` (LISA, Moran's I, Geary's C),
:mod:`~.grid` (the grid comparison), :mod:`~.hotspots` (everything at once,
writing), :mod:`~.building`, :mod:`~.report`.

Conventions
-----------
* **Gi*** uses binary weights with the room itself included (Getis & Ord
  1992/1995; the "star" statistic), whatever ``transform`` the weights carry:
  esda's analytical moments assume binary weights, and the permutation
  p-values do not depend on row standardisation.  ``z`` is esda's ``Zs``.
* **p-values.** ``p_norm`` is the analytical (normal) p-value of the z-score,
  two-sided; ``p_sim`` is the conditional-permutation pseudo p-value (one-sided,
  in the direction of the observed value: ``(extreme + 1) / (permutations +
  1)``).  Gi_Bin and the global interpretation use a two-sided ``p`` chosen by
  ``p_values``: ``"normal"`` (the default, as ArcGIS *Hot Spot Analysis* computes
  Gi_Bin) or ``"permutation"`` (``min(1, 2 * p_sim)``).  LISA always uses the
  permutation p-value (as ArcGIS *Cluster and Outlier Analysis* does).
* **Permutations.** ``permutations=None`` (the default) takes 999, or with
  ``fdr=True`` enough for the best-ranked room to pass the Benjamini-Hochberg
  threshold (:func:`permutations_needed`); an explicit number too small for
  that is refused with the number needed.
* **Dead-end rooms.** Under plain door contiguity a room with one door has
  a neighbourhood of two (itself and the corridor behind the door), so a
  quiet corridor dilutes it.  By default (``min_neighbours=2``) a room with
  fewer than two neighbours under ``doors`` or ``walls`` weights also gets
  the room with the nearest centroid one more door away (for a dead-end
  room: the nearest room on its corridor), as ArcGIS's *Generate Spatial
  Weights Matrix* adds neighbours by centroid proximity to contiguity
  weights; rooms with two or more doors keep exactly their door neighbours.
  ``min_neighbours=1`` (or 0) is plain contiguity.  The conditional
  permutation test of Gi* keeps the room's own value fixed and shuffles only
  its neighbours, so it asks "are the rooms around this one busy?"; the
  normal p-value tests the room and its neighbours together.
* **Gi_Bin** is ``+-3`` / ``+-2`` / ``+-1`` for hot/cold spots with
  ``p <= 0.01`` / ``0.05`` / ``0.10`` (99/95/90 % confidence), 0 otherwise;
  with ``fdr=True`` each level's threshold is the Benjamini-Hochberg cut-off at
  that level instead.
* **Islands** (rooms without any neighbour) have no neighbourhood to test.
  They are reported with an :class:`IslandWarning` and left out of every
  statistic (which is computed on the other rooms); their results are defined
  as ``z = 0``, ``p = 1``, ``Gi_Bin = 0``, LISA ``I = 0``, quadrant and
  cluster ``"island"``, never significant.  At least 3 connected rooms are
  needed.
* Room ids are the ``room_id`` field (``id_field``); weights use them as ids.
"""

import importlib

from .autocorrelation import GlobalAutocorrelation, LocalMoran, global_autocorrelation, local_moran
from .gi import LocalGi, local_gi
from .grid import GridHotspots, grid_hotspots
from .hotspots import HotspotResult, hotspots, write_hotspots
from .inputs import IslandWarning, StatsWarning, read_events, read_room_layers
from .significance import (
    DEFAULT_PERMUTATIONS,
    MAX_AUTO_PERMUTATIONS,
    P_VALUES,
    fdr_cutoff,
    format_p,
    gi_bins,
    permutations_needed,
)
from .values import RoomValues, room_values
from .weights import DEFAULT_MIN_NEIGHBOURS, WEIGHTS, parse_weights, room_weights

__all__ = [
    "WEIGHTS",
    "IslandWarning",
    "StatsWarning",
    "parse_weights",
    "room_weights",
    "RoomValues",
    "room_values",
    "LocalGi",
    "LocalMoran",
    "GlobalAutocorrelation",
    "GridHotspots",
    "HotspotResult",
    "local_gi",
    "local_moran",
    "global_autocorrelation",
    "grid_hotspots",
    "hotspots",
    "gi_bins",
    "fdr_cutoff",
    "P_VALUES",
    "DEFAULT_MIN_NEIGHBOURS",
    "permutations_needed",
    "write_hotspots",
    "read_room_layers",
    "read_events",
    "building_hotspots",
    "floor_summary",
]

_BUILDING = ("building_hotspots", "floor_summary")


def __getattr__(name):
    """:data:`_BUILDING` from :mod:`.building` on first use (start-up time: building loads routing)."""
    if name in _BUILDING:
        value = getattr(importlib.import_module(f"{__name__}.building"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
