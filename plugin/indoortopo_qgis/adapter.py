"""All conversions between QGIS objects and the indoortopo toolkit.

* :func:`floorplan_from_layer`: ``QgsRasterLayer`` -> :class:`indoortopo.io.Floorplan`
  (file layers are read with :func:`indoortopo.io.read_floorplan`; other
  providers through their raster blocks).
* :func:`fields_from_frame`, :func:`write_frame`: ``GeoDataFrame`` -> QGIS fields
  and feature sink (geometries through WKB).
* :func:`write_raster`: numpy array -> GeoTIFF raster destination.
* :func:`write_graph`: component tree -> ``.json`` / ``.graphml`` file.
* :func:`vector_layer_to_gdf`: ``QgsVectorLayer`` / feature source -> ``GeoDataFrame``
  (geometries through WKB, attributes, CRS as WKT; optionally reprojected
  through the context's transform context); :func:`sibling_layer` finds
  e.g. the ``adjacency`` layer in the GeoPackage of a ``rooms`` layer.
* :func:`waypoints_from_source`: point layer -> waypoints ``[(x, y, floor id), ...]``
  of a building route, in visiting order.
* :func:`progress_callback`: ``QgsProcessingFeedback`` -> toolkit progress callback.
* :func:`toolkit_errors`: toolkit exceptions -> ``QgsProcessingException``.

This module imports numpy and the toolkit, so import it only after
:func:`indoortopo_qgis.deps.require` has passed.
"""

import contextlib
import dataclasses
import os

import numpy as np
from affine import Affine
from qgis.core import (
    QgsCoordinateReferenceSystem,
    QgsFeature,
    QgsFeatureSink,
    QgsField,
    QgsFields,
    QgsGeometry,
    QgsProcessingException,
    QgsRasterLayer,
    QgsWkbTypes,
)
from qgis.PyQt.QtCore import QVariant

from indoortopo import io as tio
from indoortopo.errors import CancelledError, IndoorTopoError, render

__all__ = [
    "floorplan_from_layer",
    "qgis_crs",
    "fields_from_frame",
    "write_frame",
    "write_raster",
    "write_graph",
    "vector_layer_to_gdf",
    "sibling_layer",
    "waypoints_from_source",
    "progress_callback",
    "toolkit_errors",
    "parameter_spelling",
    "check_outputs",
]


# ---------------------------------------------------------------- errors, progress


def parameter_spelling(alg):
    """``spell(arg)`` for :func:`indoortopo.errors.render`: a toolkit argument as the label the user sees.

    The parameter is found in ``alg``'s own parameter definitions: the one
    named like the argument in capitals (``free_threshold`` ->
    ``FREE_THRESHOLD``), or ``alg.ARGUMENT_PARAMETERS[name]`` where the
    algorithm calls it otherwise.  It is spelled by its label in quotes
    (``"Invert (dark = walkable)" checked``, ``"Snap tolerance (...)" = 0.25``);
    an argument the algorithm has no parameter for gets None (the message keeps
    the Python name).
    """
    aliases = getattr(alg, "ARGUMENT_PARAMETERS", {}) if alg is not None else {}
    definitions = {d.name(): d for d in alg.parameterDefinitions()} if alg is not None else {}

    def spell(arg):
        d = definitions.get(aliases.get(arg.name, arg.name.upper()))
        if d is None:
            return None
        label = f'"{d.description()}"'
        if not arg.has_value:
            return label
        if d.type() == "boolean":
            return f"{label} {'checked' if arg.value else 'unchecked'}"
        return f"{label} = {arg.value_text()}"

    return spell


@contextlib.contextmanager
def toolkit_errors(alg=None):
    """Turn toolkit errors (and MemoryError) into QgsProcessingException with their message.

    The arguments a toolkit message names (``free_threshold=``, ``invert=True``)
    are spelled as the parameters of ``alg`` (see :func:`parameter_spelling`).
    """
    try:
        yield
    except CancelledError as exc:
        raise QgsProcessingException(f"Cancelled by the user ({exc})") from exc
    except IndoorTopoError as exc:
        raise QgsProcessingException(render(exc, parameter_spelling(alg))) from exc
    except MemoryError as exc:
        raise QgsProcessingException(
            f"Out of memory ({exc or 'MemoryError'}); try a smaller or coarser raster"
        ) from exc


_INPUT_TYPES = ("raster", "vector", "source", "file", "layer")


def _input_path(alg, d, parameters, context):
    """The file behind input parameter ``d`` (None when it is not a local file)."""
    name, kind = d.name(), d.type()
    if alg._optional(parameters, name) is None:
        return None
    if kind == "file":
        path = alg.parameterAsFile(parameters, name, context)
    elif kind == "raster":
        layer = alg.parameterAsRasterLayer(parameters, name, context)
        path = layer.source() if layer is not None else None
    else:
        layer = alg.parameterAsVectorLayer(parameters, name, context)
        if layer is None:
            layer = alg.parameterAsLayer(parameters, name, context)
        path = layer.source() if layer is not None else None
    path = (path or "").split("|")[0]
    return path if path and os.path.exists(path) else None


def _output_path(alg, d, parameters, context):
    """The file an output parameter ``d`` writes (None for temporary or memory outputs)."""
    name = d.name()
    value = alg._optional(parameters, name)
    if value is None:
        return None
    if d.type() == "fileDestination":
        path = alg.parameterAsFileOutput(parameters, name, context)
    else:
        path = alg.parameterAsOutputLayer(parameters, name, context)
    path = (path or "").split("|")[0]
    if not path or path.startswith(("memory:", "ogr:", "postgres:", "TEMPORARY_OUTPUT")):
        return None
    return path


def check_outputs(alg, parameters, context):
    """Refuse an output that is one of the algorithm's inputs, or two outputs that are one file.

    Returns ``(True, "")`` or ``(False, message)`` naming the parameters, as
    ``checkParameterValues`` does (so nothing runs and nothing is written).
    """
    inputs, outputs = [], []
    for d in alg.parameterDefinitions():
        label = f"{d.description()} ({d.name()})"
        if d.isDestination():
            path = _output_path(alg, d, parameters, context)
            if path is not None:
                outputs.append((label, path, "file"))
        elif d.type() in _INPUT_TYPES:
            path = _input_path(alg, d, parameters, context)
            if path is not None:
                inputs.append((label, path))
    try:
        tio.check_output_set(outputs, inputs)
    except IndoorTopoError as exc:
        return False, str(exc)
    return True, ""


def progress_callback(feedback, start=0.0, stop=100.0):
    """A toolkit ``progress(fraction, message)`` reporting to ``feedback``.

    Returns False (cancel) once ``feedback.isCanceled()``.
    """

    def progress(fraction, message):
        if feedback is None:
            return True
        if feedback.isCanceled():
            return False
        feedback.setProgress(start + (stop - start) * float(fraction))
        if message:
            feedback.setProgressText(message)
        return not feedback.isCanceled()

    return progress


# ---------------------------------------------------------------- input raster


def _gdal_wkt(crs):
    variant = getattr(QgsCoordinateReferenceSystem, "WKT_PREFERRED_GDAL", None)
    return crs.toWkt(variant) if variant is not None else crs.toWkt()


def _file_path(layer):
    """The file behind a GDAL raster layer, or None (WMS, memory, database...)."""
    if layer.providerType() != "gdal":
        return None
    path = layer.source().split("|")[0]
    return path if os.path.isfile(path) else None


def _read_blocks(layer, band):
    """Pixels of a non-file raster layer as (array, transform)."""
    provider = layer.dataProvider()
    cols, rows = layer.width(), layer.height()
    extent = layer.extent()
    if band is not None:
        if not 1 <= band <= layer.bandCount():
            raise QgsProcessingException(
                f"BAND={band} is out of range: layer {layer.name()} has {layer.bandCount()} band(s)"
            )
        bands = [band]
    elif layer.bandCount() in (1, 2, 3, 4):
        bands = list(range(1, layer.bandCount() + 1))
    else:
        raise QgsProcessingException(
            f"layer {layer.name()} has {layer.bandCount()} bands; set BAND (1..{layer.bandCount()})"
        )
    channels = []
    for b in bands:
        block = provider.block(b, extent, cols, rows)
        if not block.isValid():
            raise QgsProcessingException(f"cannot read band {b} of layer {layer.name()}")
        dtype = _QGIS_DTYPES.get(int(block.dataType()))
        if dtype is None:
            raise QgsProcessingException(
                f"band {b} of layer {layer.name()} has an unsupported data type ({block.dataType()})"
            )
        arr = np.frombuffer(bytes(block.data()), dtype=dtype).reshape(rows, cols)
        channels.append(arr)
    array = channels[0] if len(channels) == 1 else np.stack(channels, axis=-1)
    transform = Affine(extent.width() / cols, 0.0, extent.xMinimum(),
                       0.0, -extent.height() / rows, extent.yMaximum())
    return array, transform


def _qgis_dtypes():
    from qgis.core import Qgis

    names = {"Byte": np.uint8, "UInt16": np.uint16, "Int16": np.int16, "UInt32": np.uint32,
             "Int32": np.int32, "Float32": np.float32, "Float64": np.float64}
    enum = getattr(Qgis, "DataType", None)
    out = {}
    for name, dt in names.items():
        value = getattr(enum, name, None) if enum is not None else None
        if value is None:
            value = getattr(Qgis, name, None)
        if value is not None:
            out[int(value)] = np.dtype(dt)
    return out


_QGIS_DTYPES = _qgis_dtypes()


def floorplan_from_layer(layer, *, band=None, free_threshold=None, invert=False, pixel_size=None):
    """Read a QGIS raster layer as a :class:`~indoortopo.io.Floorplan`.

    Parameters
    ----------
    layer : QgsRasterLayer
    band : int, optional
        1-based band; default: decided by the toolkit (grey, RGB, RGBA...).
    free_threshold : float, optional
    invert : bool
    pixel_size : float, optional
        Map units per pixel for a raster without georeferencing.

    Returns
    -------
    Floorplan
        With the layer's CRS (as WKT) when the layer has a valid CRS and the
        raster is georeferenced, so a CRS set in QGIS wins over the file's.
    """
    if not isinstance(layer, QgsRasterLayer) or not layer.isValid():
        raise QgsProcessingException("INPUT is not a valid raster layer")
    path = _file_path(layer)
    if path is not None:
        plan = tio.read_floorplan(path, band=band, free_threshold=free_threshold,
                                  invert=invert, pixel_size=pixel_size)
    else:
        array, transform = _read_blocks(layer, band)
        if pixel_size is not None:
            transform = None
        plan = tio.floorplan_from_array(array, transform=transform, pixel_size=pixel_size,
                                        free_threshold=free_threshold, invert=invert,
                                        source=f"QGIS layer {layer.name()}")
    crs = layer.crs()
    if crs.isValid() and plan.georeferenced and pixel_size is None:
        plan = dataclasses.replace(plan, crs=_gdal_wkt(crs))
    return plan


def assign_crs(plan, crs):
    """The plan with the QgsCoordinateReferenceSystem ``crs`` (the CRS parameter) as its CRS.

    For a raster read without a CRS; ``indoortopo.io.with_crs`` refuses a plan
    in another CRS or in pixel units, in the words of the parameter.
    """
    from indoortopo import io as tio

    if not crs.isValid():
        return plan
    return tio.with_crs(plan, _gdal_wkt(crs), option="CRS")


def qgis_crs(plan, layer=None):
    """The plan's CRS as QgsCoordinateReferenceSystem (invalid when it has none).

    With ``layer`` (the input layer the plan was read from), its CRS object is
    returned as it is when the plan carries it, so outputs get exactly the
    input's CRS.
    """
    if plan.crs is None:
        return QgsCoordinateReferenceSystem()
    if layer is not None and layer.crs().isValid() and plan.crs == _gdal_wkt(layer.crs()):
        return QgsCoordinateReferenceSystem(layer.crs())
    return QgsCoordinateReferenceSystem.fromWkt(plan.crs)


# ---------------------------------------------------------------- vector output


def _field_type(dtype):
    if dtype.kind == "b":
        return QVariant.Bool
    if dtype.kind in "iu":
        return QVariant.LongLong if dtype.itemsize >= 4 else QVariant.Int
    if dtype.kind == "f":
        return QVariant.Double
    return QVariant.String


def fields_from_frame(gdf):
    """QgsFields for the non-geometry columns of ``gdf``, typed from their dtypes."""
    fields = QgsFields()
    geom = gdf.geometry.name
    for col in gdf.columns:
        if col == geom:
            continue
        fields.append(QgsField(str(col), _field_type(gdf[col].dtype)))
    return fields


def _value(v):
    if v is None:
        return None
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and v != v:  # NaN -> NULL
        return None
    return v


def write_frame(gdf, sink, wkb_type, feedback=None):
    """Add every row of ``gdf`` to ``sink`` (fields as :func:`fields_from_frame`).

    Geometries go through WKB and are converted to ``wkb_type`` (the sink's
    QgsWkbTypes type, e.g. MultiPolygon) when they differ.  Returns the number
    of features written.
    """
    geom_col = gdf.geometry.name
    cols = [c for c in gdf.columns if c != geom_col]
    columns = [gdf[c].tolist() for c in cols]
    n = 0
    for i, shp in enumerate(gdf.geometry):
        f = QgsFeature()
        if shp is not None and not shp.is_empty:
            g = QgsGeometry()
            g.fromWkb(shp.wkb)
            if g.wkbType() != wkb_type:
                converted = g.convertToType(QgsWkbTypes.geometryType(wkb_type),
                                            QgsWkbTypes.isMultiType(wkb_type))
                if converted.isNull():
                    raise QgsProcessingException(
                        f"cannot convert a {QgsWkbTypes.displayString(g.wkbType())} geometry to "
                        f"{QgsWkbTypes.displayString(wkb_type)} for the output layer"
                    )
                g = converted
            f.setGeometry(g)
        f.setAttributes([_value(col[i]) for col in columns])
        if not sink.addFeature(f, QgsFeatureSink.FastInsert):
            raise QgsProcessingException("cannot write a feature to the output layer")
        n += 1
        if feedback is not None and feedback.isCanceled():
            raise QgsProcessingException("Cancelled by the user while writing features")
    return n


# ---------------------------------------------------------------- raster / files


def write_raster(path, array, plan, *, nodata=None):
    """Write ``array`` (rows, cols) as a GeoTIFF at ``path`` with the plan's georeferencing."""
    tio.write_raster(path, array, transform=plan.transform, crs=plan.crs, nodata=nodata)
    return path


def write_graph(path, tree):
    """Write the component tree as ``.json`` or ``.graphml`` (decided by the suffix)."""
    with toolkit_errors():
        return str(tio.write_graph(path, tree))


# ---------------------------------------------------------------- vector input


def _attribute(v):
    """A QGIS attribute value as a plain Python value (NULL -> None)."""
    if v is None:
        return None
    if hasattr(v, "isNull") and not isinstance(v, (str, bytes)) and v.isNull():
        return None  # QVariant NULL, null QDate...
    if isinstance(v, (bool, int, float, str)):
        return v
    for conv in ("toPyDateTime", "toPyDate", "toPyTime"):
        if hasattr(v, conv):
            return getattr(v, conv)().isoformat()
    return str(v)


def vector_layer_to_gdf(layer, *, crs=None, transform_context=None, feedback=None, what="layer"):
    """A vector layer (or any QgsFeatureSource) as a GeoDataFrame.

    Parameters
    ----------
    layer : QgsVectorLayer or QgsFeatureSource
        Read with ``getFeatures()``: every field becomes a column (NULL ->
        None / NaN), geometries go through WKB (empty -> None).
    crs : QgsCoordinateReferenceSystem, optional
        Reproject the geometries to this CRS with ``transform_context``
        (the Processing context's, so the project's datum transformations
        are used).  Default: keep the layer's CRS.
    transform_context : QgsCoordinateTransformContext, optional
    feedback : QgsProcessingFeedback, optional
        Cancelling it stops the reading (QgsProcessingException).
    what : str
        Name of the input in error messages.

    Returns
    -------
    geopandas.GeoDataFrame
        Columns in the layer's field order, then ``geometry`` (``_geometry``
        if a field is called so); ``crs`` is the target or layer CRS as WKT
        (None when invalid).
    """
    import geopandas as gpd
    import pandas as pd
    from shapely import wkb as _wkb

    from qgis.core import QgsCoordinateTransform, QgsCoordinateTransformContext, QgsFeatureRequest

    src_crs = layer.sourceCrs() if hasattr(layer, "sourceCrs") else layer.crs()
    transform = None
    out_crs = src_crs
    if crs is not None and crs.isValid():
        out_crs = crs
        if src_crs.isValid() and src_crs != crs:
            transform = QgsCoordinateTransform(
                src_crs, crs, transform_context or QgsCoordinateTransformContext())
    names = [f.name() for f in layer.fields()]
    spatial = QgsWkbTypes.geometryType(layer.wkbType()) not in (
        QgsWkbTypes.NullGeometry, QgsWkbTypes.UnknownGeometry) or layer.wkbType() == QgsWkbTypes.Unknown
    columns = [[] for _ in names]
    geoms = []
    total = layer.featureCount() if hasattr(layer, "featureCount") else -1
    for i, feat in enumerate(layer.getFeatures(QgsFeatureRequest())):
        for col, v in zip(columns, feat.attributes()):
            col.append(_attribute(v))
        shp = None
        if spatial and feat.hasGeometry():
            g = QgsGeometry(feat.geometry())
            if transform is not None:
                try:
                    g.transform(transform)
                except Exception as exc:  # QgsCsException
                    raise QgsProcessingException(
                        f"cannot transform feature {feat.id()} of {what} from "
                        f"{src_crs.authid() or src_crs.description()} to "
                        f"{crs.authid() or crs.description()}: {exc}") from None
            if not g.isEmpty():
                shp = _wkb.loads(bytes(g.asWkb()))
        geoms.append(shp)
        if feedback is not None and i % 1000 == 0:
            if feedback.isCanceled():
                raise QgsProcessingException(f"Cancelled by the user while reading {what}")
            if total and total > 0:
                feedback.setProgressText(f"reading {what}: {i} of {total} features")
    if feedback is not None:  # the real count (small layers never reach a multiple of 1000)
        feedback.setProgressText(f"read {what}: {len(geoms)} features")
    geom_name = "geometry" if "geometry" not in names else "_geometry"
    data = {name: pd.Series(col, dtype=object if not col else None)
            for name, col in zip(names, columns)}
    frame = pd.DataFrame(data, index=pd.RangeIndex(len(geoms)))
    frame = frame.infer_objects()
    wkt = _gdal_wkt(out_crs) if out_crs.isValid() else None
    frame[geom_name] = gpd.GeoSeries(geoms, index=frame.index, crs=wkt)
    return gpd.GeoDataFrame(frame, geometry=geom_name, crs=wkt)


def _missing(v):
    return v is None or (isinstance(v, float) and v != v) or (isinstance(v, str) and not v.strip())


def _floor_id(v):
    """A floor field value as a floor id: text as it is (stripped), 1.0 -> "1"."""
    if isinstance(v, float) and v.is_integer():
        v = int(v)
    return str(v).strip()


def waypoints_from_source(source, *, floor_field, order_field=None, crs=None,
                          transform_context=None, feedback=None, what="WAYPOINTS"):
    """A point layer as the waypoints of a building route, in visiting order.

    Parameters
    ----------
    source : QgsVectorLayer or QgsFeatureSource
        Points (a multipoint of one point is taken as that point), in any CRS.
    floor_field : str
        Field holding each waypoint's floor id (``"F1"``; a number 1 or 1.0 is
        the id ``"1"``).
    order_field : str, optional
        Numeric field giving the visiting order (smallest first; ties keep
        the feature order).  Default: the feature order.
    crs, transform_context, feedback
        As for :func:`vector_layer_to_gdf`: the points are transformed to
        ``crs`` (the building's).
    what : str
        Name of the input in error messages.

    Returns
    -------
    list of (float, float, str)
        ``(x, y, floor id)`` per feature, as ``via`` of
        :meth:`indoortopo.building.BuildingRouter.route` takes them.

    Raises
    ------
    QgsProcessingException
        A feature without a point, without a floor, or without an order value.
    """
    frame = vector_layer_to_gdf(source, crs=crs, transform_context=transform_context,
                                feedback=feedback, what=what)
    floors = frame[floor_field].tolist()
    order = frame[order_field].tolist() if order_field else list(range(len(frame)))
    keyed = []
    for i, (shp, floor, key) in enumerate(zip(frame.geometry, floors, order)):
        where = f"{what}: feature {i + 1} (in the layer's order)"
        if shp is not None and shp.geom_type == "MultiPoint" and len(shp.geoms) == 1:
            shp = shp.geoms[0]
        if shp is None or shp.is_empty or shp.geom_type != "Point":
            kind = "no geometry" if shp is None or shp.is_empty else f"a {shp.geom_type}"
            raise QgsProcessingException(
                f"{where} has {kind}; every waypoint must be one point")
        if _missing(floor):
            raise QgsProcessingException(
                f"{where} has no floor in field {floor_field!r}; give every waypoint its floor id")
        if order_field and _missing(key):
            raise QgsProcessingException(
                f"{where} has no value in the order field {order_field!r}; number every waypoint, "
                "or leave the order field empty to visit them in the layer's order")
        keyed.append(((key, i), (float(shp.x), float(shp.y), _floor_id(floor))))
    keyed.sort(key=lambda item: item[0])
    return [point for _, point in keyed]


def sibling_layer(layer, name):
    """The layer ``name`` of the same GeoPackage / multi-layer file as ``layer``, or None.

    E.g. the ``adjacency`` layer beside the ``rooms`` layer of a GeoPackage
    written by *Rooms and doors* or ``indoortopo rooms``.
    """
    from qgis.core import QgsVectorLayer

    if layer is None or not hasattr(layer, "providerType") or layer.providerType() != "ogr":
        return None
    parts = layer.source().split("|")
    path = parts[0]
    if not os.path.isfile(path) or not path.lower().endswith((".gpkg", ".sqlite")):
        return None
    if any(p == f"layername={name}" for p in parts[1:]):
        return None  # it is that layer itself
    sib = QgsVectorLayer(f"{path}|layername={name}", name, "ogr")
    return sib if sib.isValid() else None
