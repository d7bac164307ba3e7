"""Multi-floor buildings: floor plans joined by stairs, elevators and ramps.

A :class:`Building` is a set of :class:`Floor` s (each a
:class:`~indoortopo.io.Floorplan` with a floor id, level number and
elevation) and a set of :class:`Connector` s (stairs, elevators, ramps:
points or polygons in map coordinates, with the floors they serve).
Topology is extracted per floor in 2D (:func:`building_rooms`); connectors
add *vertical adjacency* edges between the rooms they join, and
:class:`BuildingRouter` finds routes from ``(x, y, floor)`` to ``(x, y,
floor)`` through connectors, optionally through waypoints (``via``), and
:func:`building_alternatives` up to ``k`` distinct routes (other connectors,
other corridors; the rules are in :mod:`indoortopo.building.alternatives`).

Modules: :mod:`~.model` (floors, connectors, the building and its grid),
:mod:`~.spec` (the meaning of a building file's keys; the file is read by
:mod:`indoortopo.io.building_spec`), :mod:`~.rooms` (rooms and vertical
adjacency), :mod:`~.router` (routes across floors), :mod:`~.route` (route
results), :mod:`~.alternatives`, :mod:`~.guidance`, :mod:`~.sample` (the
bundled sample building).  Hot spots over a building's rooms are statistics:
:func:`indoortopo.stats.building_hotspots` (stats imports building, never
the other way round).

The building file
-----------------
A YAML (``.yaml``/``.yml``) or JSON (``.json``) file; relative paths are
relative to the file::

    name: Sample office            # optional
    walking_speed: 1.3             # m/s, converts connector costs in seconds (optional)
    floors:
      - id: F0                     # unique floor id (text)
        level: 0                   # integer level number (default: position in the list)
        elevation: 0.0             # metres (default: 3 m x level)
        raster: sample_floor.tif   # any plan io.read_floorplan reads
        # optional reading options: band, free_threshold, invert, pixel_size
      - id: F1
        level: 1
        elevation: 3.5
        raster: sample_floor2.tif
        # crs: EPSG:25832          # optional: CRS of a raster that has none (PNG + world file)
    connectors: sample_connectors.geojson   # a vector file, or a list (below)

The first floor sets the building's CRS and grid.  A floor in the same CRS
keeps its own raster, whatever its origin and pixel size: floors meet only
through connectors in map coordinates, so nothing needs resampling.  A floor
in another CRS is reprojected onto the first floor's grid (its transform,
shape and CRS; nearest neighbour, blocked outside the floor's raster), and
its ``Floor.reprojected`` and ``Floorplan.source`` say so (``building
validate`` reports it as *info*).  The floors cannot be aligned -- an error
naming the floor, both CRSs and the fix -- when one has a CRS and another
has none, when there is no transformation between the CRSs, when less than
half of the floor's walkable area lies on the first floor's raster (a
warning when any of it is cut off), or when the first floor's pixels are
more than twice as large as the floor's (resampling would close doors; warp
the floor into the building's CRS at its own resolution instead, e.g. with
``gdalwarp -t_srs``).  Floors without a CRS must all be in one local frame.
``crs`` gives the CRS of a georeferenced raster that has none, e.g. a PNG
with a world file; it cannot contradict a raster's own CRS, and it needs
map coordinates (not pixel units or ``pixel_size``).

Connectors are features with the properties ``id`` (text), ``kind``
(``stairs``, ``elevator`` or ``ramp``), ``floors`` (the floor ids it serves:
a JSON list or comma-separated text), and optionally ``cost`` (one
traversal between two consecutive served floors), ``cost_unit`` (``m``
walking-equivalent metres, default, or ``s`` seconds), ``step_free``
(default: true for elevators and ramps, false for stairs) and ``floor``
(the floor the feature is drawn on: features with the same ``id`` and
different ``floor`` give the connector's shape per floor).  The geometry is
a point or a polygon in map coordinates of the building's CRS (the first
floor's), also on floors that were reprojected; a connector layer is not
reprojected, whatever CRS its file declares.  A GeoJSON file is read with the
standard library; other formats (GeoPackage, shapefile) through geopandas.
Inline, a connector is a mapping with the same keys plus ``x`` and ``y``
(a point) or ``polygon`` (a list of ``[x, y]``)::

    connectors:
      - {id: S1, kind: stairs, floors: [F0, F1], x: 413002.5, y: 5317990.0}

Costs
-----
A connector's traversal is converted to *walking-equivalent metres*: its
``cost`` times the number of floor steps (seconds times ``walking_speed``),
or by default from the elevation difference ``dz``: stairs ``4 dz``
(:data:`STAIRS_FACTOR`), ramps ``12 dz`` (:data:`RAMP_FACTOR`, a 1:12
ramp), elevators ``(20 s + dz / 1 m/s) * walking_speed``.  In the route
cost, a walking-equivalent metre costs what a metre walked at the
connector's landings costs in the router's weighting: factor 1 for
``plain``, ``1 / (h_a + h_b)`` for ``height`` and ``(1 - blend) + 2 blend /
(h_a + h_b)`` for ``blend``, where ``h_a, h_b`` are the heights (layers) of
the connector's access pixels on the two floors -- a stairwell is taken to
be as open as its landings.  Metres are converted to map units with the
plan's metres per map unit when known (else a map unit is a metre).
"""


from .alternatives import (
    ALTERNATIVE_METHODS,
    MAX_SHARING,
    BuildingAlternative,
    BuildingAlternatives,
    building_alternatives_layer,
)
from .guidance import BuildingGuidance, BuildingInstruction
from .model import (
    CONNECTOR_KINDS,
    DEFAULT_WALKING_SPEED,
    ELEVATOR_SPEED,
    ELEVATOR_WAIT,
    RAMP_FACTOR,
    STAIRS_FACTOR,
    STAIRS_PENALTY,
    Building,
    Connector,
    Floor,
    Problem,
)
from .rooms import BuildingRooms, building_room_graph, building_rooms, connector_layer
from .route import BuildingRoute, Leg, Transfer, route_legs_layer
from .router import BuildingRouter, building_alternatives, building_route, guide_building
from .spec import connectors_from_frame, load_building, read_connectors, validate_building

__all__ = ["Floor", "Connector", "Building", "Problem", "BuildingRooms", "BuildingRouter",
           "BuildingRoute", "Leg", "Transfer", "CONNECTOR_KINDS", "STAIRS_FACTOR", "RAMP_FACTOR",
           "ELEVATOR_WAIT", "ELEVATOR_SPEED", "STAIRS_PENALTY", "DEFAULT_WALKING_SPEED",
           "load_building", "validate_building", "read_connectors", "connectors_from_frame",
           "building_rooms", "building_route", "connector_layer", "route_legs_layer",
           "building_room_graph", "guide_building",
           "BuildingInstruction", "BuildingGuidance", "building_alternatives", "BuildingAlternatives",
           "BuildingAlternative", "building_alternatives_layer", "ALTERNATIVE_METHODS", "MAX_SHARING"]
