"""Reading floorplans and writing results: the only package that touches files.

A floorplan is a boolean raster, ``True`` = walkable (free), in (row, col)
order, with an affine ``transform`` (rasterio convention: ``transform * (col,
row)`` is the map position of the pixel's upper-left corner) and a ``crs``
(WKT string, or ``None`` for a local frame or pixel units).

Inputs read by :func:`read_floorplan`:

* any raster GDAL reads (GeoTIFF first of all), keeping CRS and transform;
* PNG, JPEG, BMP, GIF, PGM, with an optional world file (``.pgw``, ``.pngw``,
  ``.jgw``, ``.bpw``, ``.gfw``, ``.wld``, ``.tfw``, ...);
* ROS ``map_server`` YAML files (the image they name, with ROS semantics);
* Moving AI ``.map`` grids (``type octile``).

Other inputs are read as they are, for the caller to check: vector layers
(:func:`read_vector`, :func:`list_layers`, :func:`choose_layer`), CSV tables
(:func:`read_table`) and JSON (:func:`read_json`); :func:`file_checksum` and
:func:`dataset_checksum` hash files for provenance.

Writers (:func:`write_raster`, :func:`write_layers`, :func:`write_json`,
:func:`write_text`, :func:`write_png`, :func:`atomic_output`) validate the
output path first (:func:`check_output_path`) and are atomic: they write into
a hidden temporary folder beside the destination and move the finished file
into place, so a failure leaves nothing behind and never a half-written file.
Inside :func:`output_set` the outputs of several writers are committed as one
unit (journaled renames at the end of the block); :func:`check_output_set`
refuses an output that is an input or another output, before any work.
Writing a GeoPackage that exists replaces only the layers written and keeps
every other layer (like ``ogr2ogr -update``).  See :mod:`indoortopo.io.atomic`.

Modules (everything public is re-exported here, so ``indoortopo.io.read_floorplan``
and ``from indoortopo.io import write_layers`` keep working):

* :mod:`~indoortopo.io.floorplan`: reading floorplans (rasters, world files, ROS
  YAML, Moving AI maps), binarisation, CRS checks, :func:`plan_shape`;
* :mod:`~indoortopo.io.layers`: vector layers, reading and writing (GeoPackage update rule);
* :mod:`~indoortopo.io.raster`: GeoTIFF and PNG writers;
* :mod:`~indoortopo.io.formats`: YAML (bounded), JSON, CSV, text, graphs, checksums;
* :mod:`~indoortopo.io.outputs`: output path checks, output sets, :func:`atomic_output`,
  :func:`write_bytes_atomic`;
* :mod:`~indoortopo.io.memory`: memory estimate and probe (available and total memory, cgroup limits);
* :mod:`~indoortopo.io.building_spec`: building files (YAML/JSON) and connector layers as a format;
* :mod:`~indoortopo.io.batch_files`: batch manifests (CSV/YAML) as a format, plan downloads, the
  stop marker of a batch output folder;
* :mod:`~indoortopo.io.atomic`: temporaries, journals, fault points (the machinery).
"""

from .atomic import output_set
from .building_spec import (
    frame_records,
    inline_connector_records,
    read_building_spec,
    read_connector_records,
    spec_number,
)
from .batch_files import (
    STOP_MARKER,
    blank_cell,
    clear_stop_marker,
    download,
    read_manifest_rows,
    stop_requested,
    write_stop_marker,
)
from .floorplan import (
    READ_BYTES_PER_PIXEL,
    RASTERIO_ERRORS,
    UNKNOWN_GREYS,
    UNKNOWN_SHARE,
    Floorplan,
    OpenRaster,
    floorplan_from_array,
    geographic_problem,
    plan_shape,
    raster_palette,
    read_floorplan,
    read_floorplan_any_crs,
    ros_map_image,
    with_crs,
)
from .formats import (
    YAML_MAX_BYTES,
    YAML_MAX_NODES,
    dataset_checksum,
    existing_path,
    file_checksum,
    finite_number,
    iter_csv,
    parse_json_file,
    read_joblib,
    read_json,
    read_table,
    read_yaml,
    short_repr,
    write_graph,
    write_joblib,
    write_json,
    write_text,
)
from .layers import choose_layer, list_layers, read_vector, write_layers
from .memory import MEMORY_LIMIT_ENV, available_memory, format_bytes, memory_check, total_memory
from .outputs import (
    atomic_output,
    check_output_path,
    check_output_set,
    gpkg_contents,
    recover_outputs,
    vector_driver,
    write_bytes_atomic,
)
from .raster import write_png, write_raster

__all__ = [
    "Floorplan",
    "floorplan_from_array",
    "with_crs",
    "read_floorplan",
    "existing_path",
    "list_layers",
    "choose_layer",
    "read_vector",
    "read_table",
    "read_json",
    "read_yaml",
    "short_repr",
    "finite_number",
    "file_checksum",
    "dataset_checksum",
    "check_output_path",
    "vector_driver",
    "write_raster",
    "write_layers",
    "write_json",
    "write_text",
    "write_graph",
    "write_png",
    "atomic_output",
    "output_set",
    "check_output_set",
    "recover_outputs",
    "memory_check",
    "READ_BYTES_PER_PIXEL",
    "MEMORY_LIMIT_ENV",
    "YAML_MAX_BYTES",
    "YAML_MAX_NODES",
    # public since io became a package (used by other modules):
    "plan_shape",
    "parse_json_file",
    "iter_csv",
    "write_bytes_atomic",
    "read_floorplan_any_crs",
    "geographic_problem",
    "OpenRaster",
    "raster_palette",
    "RASTERIO_ERRORS",
    "format_bytes",
    "available_memory",
    "gpkg_contents",
    "UNKNOWN_GREYS",
    "UNKNOWN_SHARE",
    # batch runs and building files (formats owned here since issue 21):
    "ros_map_image",
    "total_memory",
    "read_manifest_rows",
    "blank_cell",
    "download",
    "STOP_MARKER",
    "stop_requested",
    "write_stop_marker",
    "clear_stop_marker",
    "read_joblib",
    "write_joblib",
    "read_building_spec",
    "read_connector_records",
    "inline_connector_records",
    "frame_records",
    "spec_number",
]
