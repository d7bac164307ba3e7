"""Whole jobs on a :class:`~indoortopo.io.Floorplan`, as the CLI and the QGIS plugin run them.

Each job is one call that takes a plan and options and returns a frozen
result holding the pixel results and the GIS layers in the plan's CRS.  Jobs
report progress to an optional ``progress(fraction, message)`` callback,
which may return ``False`` to cancel (raising
:class:`~indoortopo.errors.CancelledError`).  Writing files is left to
:mod:`indoortopo.io`.
"""

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .. import _compile
from .._validate import Progress
from ..errors import ArgumentError
from ..io import Floorplan, memory_check
from .pyramid import Components, Pyramid, contraction_pyramid
from .rooms import NARROW_DOOR_M, Rooms, _check_needs_pixel_size, _default_steps, _method_options, segment_rooms
from .tree import ComponentTree, component_tree

__all__ = ["RoomsResult", "PyramidResult", "TreeResult", "rooms_job", "pyramid_job", "tree_job",
           "BYTES_PER_PIXEL"]

BYTES_PER_PIXEL = 40
"""Working memory of the rooms job per pixel (upper bound used for the memory check)."""


def _check_plan(plan):
    if not isinstance(plan, Floorplan):
        raise TypeError(
            f"plan must be an indoortopo.io.Floorplan (from read_floorplan or floorplan_from_array), "
            f"got {type(plan).__name__}"
        )
    memory_check(plan.shape, BYTES_PER_PIXEL, what=f"the rooms job on {plan.source}")


def _vector():
    """:mod:`indoortopo.topology.vector`, imported with its geopandas when a job's layers are first built."""
    from . import vector  # lazy: start-up: vector imports geopandas, needed only for layers
    return vector


@dataclass(frozen=True, eq=False)
class PyramidResult:
    """Result of :func:`pyramid_job`: the pyramid and, if asked, components at ``tau``."""

    plan: Floorplan
    pyramid: Pyramid
    components: "Components | None"

    @cached_property
    def component_layer(self):
        """GeoDataFrame of component polygons (None without ``tau``)."""
        if self.components is None:
            return None
        return _vector().component_layer(self.components, transform=self.plan.transform,
                                      crs=self.plan.crs)


@dataclass(frozen=True, eq=False)
class RoomsResult:
    """Result of :func:`rooms_job`.

    Attributes
    ----------
    plan, pyramid, rooms
        The input and the pixel results.
    tree : ComponentTree
        The component tree of the plan (built on first use when the rooms
        come from a cut plan, ``openings=True``).
    layers : dict of GeoDataFrame
        ``rooms``, ``doors`` and ``adjacency`` in the plan's CRS (built on first use).
    tree_layers : dict of GeoDataFrame
        ``nodes`` and ``links`` of the component tree (built on first use).
    """

    plan: Floorplan
    pyramid: Pyramid
    rooms: Rooms
    _tree: "ComponentTree | None" = field(repr=False, default=None)
    _progress: Progress = field(repr=False, default=None)

    @cached_property
    def tree(self):
        return self._tree if self._tree is not None else component_tree(self.pyramid)

    @cached_property
    def layers(self):
        if self._progress:
            self._progress(0.9, "vectorising rooms, doors and adjacency")
        return _vector().room_layers(self.rooms, transform=self.plan.transform, crs=self.plan.crs,
                                     pixel_size=self.plan.metres_per_pixel)

    @cached_property
    def tree_layers(self):
        return _vector().tree_layers(self.tree, transform=self.plan.transform, crs=self.plan.crs)


@dataclass(frozen=True, eq=False)
class TreeResult:
    """Result of :func:`tree_job`: the pyramid, its component tree and the tree layers."""

    plan: Floorplan
    pyramid: Pyramid
    tree: ComponentTree

    @cached_property
    def tree_layers(self):
        """``nodes`` (points) and ``links`` (lines) of the tree as GeoDataFrames."""
        return _vector().tree_layers(self.tree, transform=self.plan.transform, crs=self.plan.crs)


def tree_job(plan, *, progress=None):
    """The component tree of a plan (without segmenting rooms).

    Examples
    --------
    >>> import numpy as np
    >>> from indoortopo.io import floorplan_from_array
    >>> free = np.zeros((7, 13), bool); free[1:6, 1:6] = free[1:6, 7:12] = True; free[3, 6] = True
    >>> r = tree_job(floorplan_from_array(free))
    >>> r.tree.n_kernels, len(r.tree_layers["nodes"])
    (2, 5)
    """
    _check_plan(plan)
    prog = Progress(progress)
    _compile.prepare("tree", prog)
    prog(0.0, "computing heights")
    pyr = contraction_pyramid(plan.free)
    prog(0.3, "building the component tree")
    tree = component_tree(pyr)
    prog(1.0, f"{tree.n_nodes} tree nodes, {tree.n_kernels} kernels")
    return TreeResult(plan=plan, pyramid=pyr, tree=tree)


def pyramid_job(plan, *, tau=None, progress=None):
    """Heights (and degrees, on access) of a plan, and components at layer ``tau``.

    Examples
    --------
    >>> import numpy as np
    >>> from indoortopo.io import floorplan_from_array
    >>> free = np.zeros((7, 13), bool); free[1:6, 1:6] = free[1:6, 7:12] = True; free[3, 6] = True
    >>> r = pyramid_job(floorplan_from_array(free), tau=1)
    >>> r.pyramid.levels, r.components.count, len(r.component_layer)
    (3, 2, 2)
    """
    _check_plan(plan)
    prog = Progress(progress)
    _compile.prepare("pyramid", prog)
    prog(0.0, "computing heights")
    pyr = contraction_pyramid(plan.free)
    comps = None
    if tau is not None:
        prog(0.6, f"labelling the components of layer {tau}")
        comps = pyr.components(tau)
    prog(1.0, "done")
    return PyramidResult(plan=plan, pyramid=pyr, components=comps)


def rooms_job(plan, *, method="merge", openings=None, furniture=None, scan=None, pyramid=None,
              progress=None):
    """Rooms, doors and the room graph of a plan.

    Parameters
    ----------
    plan : Floorplan
    method : str
        Room method, see :data:`indoortopo.topology.rooms.METHODS`; the default
        ``"merge"`` gets the plan's metres per pixel (when its units are
        metres) so that it can treat furniture-sized blocked specks as floor.
    openings : bool, optional
        Also cut wide openings between wall ends into doors (open cubicles,
        rooms open along one side); needs a plan in metres.  See
        :func:`indoortopo.topology.rooms.segment_rooms`.  Default: on for the merge
        method on a plan in metres.
    furniture : bool, optional
        Draw each room over the furniture in it and against its walls (the
        room polygons then cover it, so their areas add up to the free area
        plus that furniture); needs a plan in metres.  Default: as
        ``openings``, except on a scan.
    scan : bool, optional
        Segment the plan as a robot's scan (see
        :func:`indoortopo.topology.rooms.segment_rooms`): default on when the plan
        has unknown space (``Floorplan.unknown``, read from a ROS YAML or the
        grey of unknown space); ``False`` segments it as a drawing.
    pyramid : Pyramid, optional
        The plan's contraction pyramid, if already built (the routing jobs
        pass theirs, so that they get these same rooms without a second one).
    progress : callable, optional
        ``progress(fraction, message)``; return ``False`` to cancel.

    Returns
    -------
    RoomsResult

    Examples
    --------
    >>> import numpy as np
    >>> from indoortopo.io import floorplan_from_array
    >>> free = np.zeros((7, 13), bool); free[1:6, 1:6] = free[1:6, 7:12] = True; free[3, 6] = True
    >>> r = rooms_job(floorplan_from_array(free, pixel_size=0.5))
    >>> r.rooms.count, [len(r.layers[k]) for k in ("rooms", "doors", "adjacency")]
    (2, [2, 1, 1])
    >>> float(r.layers["rooms"].area.sum()) == r.plan.free_area
    True
    """
    _check_plan(plan)
    metric = "pixel_size" in _method_options(method)  # the method can use the scale
    if scan is None:
        scan = plan.unknown is not None and bool(plan.unknown.any())
    scan = bool(scan)
    openings, furniture = _default_steps(openings, furniture, metric and plan.metres_per_pixel is not None, scan)
    what = "openings" if openings else "furniture" if furniture else None
    if what and plan.metres_per_pixel is None:
        raise ArgumentError(
            f"{what} needs a plan in metres: its CRS is not metric and no pixel size is known; "
            "give the pixel size (--pixel-size METRES) or a plan in a projected CRS"
        )
    if what:
        _check_needs_pixel_size(method, what)  # before the work, not after the tree
    prog = Progress(progress)
    _compile.prepare("scan" if scan else "rooms", prog)
    prog(0.0, "computing heights")
    if pyramid is not None and (not isinstance(pyramid, Pyramid) or pyramid.shape != plan.shape):
        raise ArgumentError("pyramid must be the Pyramid of this plan (same shape)")
    pyr = contraction_pyramid(plan.free) if pyramid is None else pyramid
    if openings or scan:  # the rooms come from the cut (or turned) plan's tree; the plan's own on demand
        tree = None
    else:
        prog(0.2, "building the component tree")
        tree = component_tree(pyr)
    prog(0.6, "segmenting rooms and doors")
    # the merge method fills furniture-sized specks when it knows the scale
    options = {"pixel_size": plan.metres_per_pixel} if metric else {}
    if scan:
        share = 0.0 if plan.unknown is None else np.count_nonzero(plan.unknown) / plan.unknown.size
        prog(0.6, f"the plan is a scan ({share:.0%} unknown space): segmenting it as one")
    rooms = segment_rooms(pyr, tree=tree, method=method, openings=openings, furniture=furniture,
                          unknown=plan.unknown, scan=scan, **options)
    if rooms.notes:
        prog(0.8, rooms.notes)
    extra = f", {rooms.unassigned} free px unassigned" if rooms.unassigned else ""
    prog(0.8, f"{rooms.count} rooms, {rooms.doors.count} doors{extra}")
    if scan and plan.metres_per_pixel is not None and rooms.doors.count:
        k = int(np.count_nonzero(rooms.doors.narrow(plan.metres_per_pixel)))
        if k:
            prog(0.8, f"{k} of {rooms.doors.count} doors narrower than {NARROW_DOOR_M:g} m: gaps in scanned "
                      "walls or between clutter, check them (doors layer field narrow = 1)")
    return RoomsResult(plan=plan, pyramid=pyr, rooms=rooms, _tree=tree, _progress=prog)
