"""The bundled two-floor sample building: the sample floor plus a second floor.

:func:`sample_building` draws the second floor with the same generator as the
first (:func:`indoortopo.synthetic.office_floor`, another seed, the same
outline, transform and CRS) and places two connectors where both floors are
open: stairs (a 1 m square polygon) near the west end and an elevator (a
point) near the east end.  ``scripts/make_building_sample.py`` writes
``indoortopo/data/sample_floor2.tif``, ``sample_connectors.geojson`` and
``sample_building.yaml``.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import synthetic
from ..topology.pyramid import contraction_pyramid

__all__ = ["SampleBuilding", "sample_building", "second_floor", "building_path",
           "FLOOR2_SEED", "STOREY"]

FLOOR2_SEED = 8
"""Seed of the second floor's generator."""

STOREY = 3.5
"""Metres between the two floors."""


@dataclass(frozen=True, eq=False)
class SampleBuilding:
    """The two floors' masks and the connectors (map coordinates).

    Attributes
    ----------
    floor1, floor2 : ndarray of bool, shape (600, 900)
    connectors : list of dict
        GeoJSON features (id, kind, floors, step_free; Point or Polygon).
    """

    floor1: np.ndarray
    floor2: np.ndarray
    connectors: list


def second_floor():
    """The second floor's :class:`~indoortopo.synthetic.SyntheticPlan`."""
    return synthetic.office_floor((600, 900), seed=FLOOR2_SEED, pixel_size=0.05)


def _best(both, cols):
    sub = np.zeros_like(both)
    sub[:, cols] = both[:, cols]
    flat = int(np.argmax(sub))  # first pixel of the highest common clearance
    return divmod(flat, both.shape[1])


def sample_building():
    """Floors and connectors of the sample building (deterministic).

    Examples
    --------
    >>> b = sample_building()
    >>> [f["properties"]["kind"] for f in b.connectors], b.floor2.shape
    (['stairs', 'elevator'], (600, 900))
    """
    f1 = synthetic.sample_plan().free
    f2 = second_floor().free
    h = np.minimum(contraction_pyramid(f1).height, contraction_pyramid(f2).height)
    cols = f1.shape[1]
    t = synthetic.sample_transform()
    feats = []
    for cid, kind, band in (("S1", "stairs", slice(0, cols // 5)),
                            ("E1", "elevator", slice(cols - cols // 5, cols))):
        r, c = _best(h, band)
        x, y = t.c + (c + 0.5) * t.a, t.f + (r + 0.5) * t.e
        x, y = round(x, 3), round(y, 3)
        if kind == "stairs":
            geom = {"type": "Polygon", "coordinates": [[[x - 0.5, y - 0.5], [x + 0.5, y - 0.5],
                                                         [x + 0.5, y + 0.5], [x - 0.5, y + 0.5],
                                                         [x - 0.5, y - 0.5]]]}
        else:
            geom = {"type": "Point", "coordinates": [x, y]}
        feats.append({"type": "Feature", "geometry": geom,
                      "properties": {"id": cid, "kind": kind, "floors": ["F1", "F2"],
                                     "step_free": kind != "stairs"}})
    return SampleBuilding(floor1=f1, floor2=f2, connectors=feats)


def building_path():
    """Path of the bundled sample building file."""
    return Path(__file__).parent.parent / "data" / "sample_building.yaml"
