"""Bad inputs, missing dependencies and cancelling give clear QgsProcessingExceptions."""

import contextlib
import signal

import numpy as np
import pytest
from qgis.core import QgsProcessingException, QgsProcessingFeedback

from conftest import CRS, _transform

import processing
from indoortopo import io as tio

SINKS = {"ROOMS": "TEMPORARY_OUTPUT", "DOORS": "TEMPORARY_OUTPUT", "ADJACENCY": "TEMPORARY_OUTPUT"}


class _Messages(QgsProcessingFeedback):
    def __init__(self, cancel=False):
        super().__init__()
        self.errors = []
        self.progress_calls = 0
        if cancel:
            self.cancel()

    def reportError(self, error, fatalError=False):  # noqa: N802,N803
        self.errors.append(error)
        super().reportError(error, fatalError)


def _run_error(alg, params, feedback=None):
    """Run ``alg``, expect a QgsProcessingException; return its text plus reported errors."""
    fb = feedback or _Messages()
    with pytest.raises(QgsProcessingException) as info:
        processing.run(alg, params, feedback=fb)
    return " | ".join([str(info.value)] + fb.errors)


def test_float_dem_is_refused(plugin, tmp_path):
    dem = tmp_path / "dem.tif"
    rng = np.random.default_rng(0)
    tio.write_raster(dem, (100 + rng.random((40, 50)) * 30).astype(np.float32),
                     transform=_transform(), crs=CRS)
    msg = _run_error("indoortopo:rooms", {"INPUT": str(dem), **SINKS})
    assert "floating-point raster" in msg and 'pass "Free threshold (grey >= it is walkable)"' in msg
    assert "free_threshold" not in msg


def test_float_dem_with_threshold_runs(plugin, tmp_path):
    dem = tmp_path / "dem2.tif"
    arr = np.zeros((40, 50), np.float32)
    arr[5:35, 5:45] = 10.0
    tio.write_raster(dem, arr, transform=_transform(), crs=CRS)
    res = processing.run("indoortopo:rooms", {"INPUT": str(dem), "FREE_THRESHOLD": 5.0, **SINKS})
    assert res["ROOM_COUNT"] == 1


def test_ambiguous_band_count_needs_band(plugin, tmp_path, office):
    five = tmp_path / "five.tif"
    band = office.free.astype(np.uint8) * 255
    tio.write_raster(five, np.stack([band] * 5), transform=_transform(), crs=CRS)
    msg = _run_error("indoortopo:rooms", {"INPUT": str(five), **SINKS})
    assert "5 bands" in msg and 'pass "Band (default: automatic)"' in msg and "band=" not in msg
    res = processing.run("indoortopo:components", {"INPUT": str(five), "BAND": 3, "TAU": 0,
                                                   "OUTPUT": "TEMPORARY_OUTPUT"})
    assert res["COUNT"] >= 1


def test_invert_of_white_plan_has_no_walls(plugin, two_rooms_tif):
    # Inverting makes the walls walkable: still a valid plan (one connected wall ring region).
    res = processing.run("indoortopo:components", {"INPUT": str(two_rooms_tif), "INVERT": True,
                                                   "TAU": 0, "OUTPUT": "TEMPORARY_OUTPUT"})
    assert res["COUNT"] == 1


def test_pixel_size_conflicts_with_georeferencing(plugin, two_rooms_tif):
    msg = _run_error("indoortopo:rooms", {"INPUT": str(two_rooms_tif), "PIXEL_SIZE": 0.5, **SINKS})
    assert '"Pixel size in map units (no georeference)" = 0.5 conflicts' in msg
    assert 'remove "Pixel size in map units (no georeference)"' in msg and "pixel_size" not in msg


def test_pixel_size_for_ungeoreferenced_raster(plugin, tmp_path):
    from indoortopo import synthetic

    plan = synthetic.two_rooms_and_door()
    raw = tmp_path / "scan.tif"
    tio.write_raster(raw, plan.free.astype(np.uint8) * 255, transform=None, crs=None)
    res = processing.run("indoortopo:rooms", {"INPUT": str(raw), "PIXEL_SIZE": 0.5, **SINKS})
    area = sum(f["area"] for f in res["ROOMS"].getFeatures())
    assert area == pytest.approx((2 * 20 * 30 + 4 * 2) * 0.25)


def test_missing_dependency_is_reported_with_install_command(plugin, two_rooms_tif, monkeypatch):
    from indoortopo_qgis import deps

    real = deps._importable
    monkeypatch.setattr(deps, "_importable", lambda m: False if m == "numba" else real(m))
    msg = _run_error("indoortopo:rooms", {"INPUT": str(two_rooms_tif), **SINKS})
    assert "numba" in msg and "scipy" not in msg
    assert "-m pip install" in msg and msg.rstrip().count("numba") >= 2


def test_missing_dependencies_keep_the_provider_loadable(plugin, monkeypatch):
    import importlib
    import sys

    from qgis.core import QgsApplication

    from indoortopo_qgis import deps

    monkeypatch.setattr(deps, "_importable", lambda m: m not in ("numba", "geopandas"))
    assert deps.missing_dependencies() == ["numba", "geopandas"]
    cmd = deps.install_command(["numba", "geopandas"])
    assert cmd.endswith("-m pip install --break-system-packages numba geopandas") or \
        cmd.endswith("-m pip install numba geopandas")
    # A fresh provider (as at QGIS start-up) loads without touching the toolkit.
    for mod in [m for m in sys.modules if m.startswith("indoortopo_qgis.")]:
        monkeypatch.delitem(sys.modules, mod)
    provider_mod = importlib.import_module("indoortopo_qgis.provider")
    prov = provider_mod.IndoorTopoProvider()
    prov.loadAlgorithms()
    registered = QgsApplication.processingRegistry().providerById("indoortopo")
    assert registered is not None
    assert {a.name() for a in prov.algorithms()} == {a.name() for a in registered.algorithms()}
    assert len(prov.algorithms()) >= 5
    assert "indoortopo_qgis.adapter" not in sys.modules
    del prov


class _CancelAt(QgsProcessingFeedback):
    """Cancels itself at its ``at``-th progress report; records every progress value after it."""

    def __init__(self, at):
        super().__init__()
        self.at = at
        self.reports = 0
        self.after_cancel = []

    def setProgress(self, progress):  # noqa: N802
        self.reports += 1
        if self.isCanceled():
            self.after_cancel.append(progress)
        super().setProgress(progress)
        if self.reports == self.at:
            self.cancel()


@contextlib.contextmanager
def _guard(seconds):
    """Fail (instead of hanging the suite) if the block runs longer than ``seconds``."""
    def expired(signum, frame):
        raise TimeoutError(f"still running {seconds} s after the cancel request")

    old = signal.signal(signal.SIGALRM, expired)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


@pytest.mark.parametrize("at", [1, 3])
def test_cancelling_stops_at_the_next_progress_step_with_no_outputs(plugin, office_tif, tmp_path, at):
    """What cancelling promises: the job stops at its next progress step (no progress is
    reported after the request), raises 'Cancelled', and writes none of the outputs."""
    out = {"ROOMS": tmp_path / "rooms.gpkg", "DOORS": tmp_path / "doors.gpkg",
           "ADJACENCY": tmp_path / "adjacency.gpkg", "LABELS": tmp_path / "labels.tif"}
    fb = _CancelAt(at)
    with _guard(300), pytest.raises(QgsProcessingException, match="Cancelled by the user"):
        processing.run("indoortopo:rooms", {"INPUT": str(office_tif),
                                            **{k: str(v) for k, v in out.items()}}, feedback=fb)
    assert fb.isCanceled() and fb.reports == at
    assert fb.after_cancel == []
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_cancelled_before_the_start_runs_nothing(plugin, office_tif, tmp_path):
    fb = _Messages(cancel=True)
    msg = _run_error("indoortopo:rooms", {"INPUT": str(office_tif),
                                          "ROOMS": str(tmp_path / "rooms.gpkg"),
                                          "DOORS": "TEMPORARY_OUTPUT",
                                          "ADJACENCY": "TEMPORARY_OUTPUT"}, feedback=fb)
    assert "Cancelled" in msg and fb.progress() == 0
    assert list(tmp_path.iterdir()) == []


def test_missing_input_file(plugin, tmp_path):
    msg = _run_error("indoortopo:rooms", {"INPUT": str(tmp_path / "nope.tif"),
                                          "ROOMS": str(tmp_path / "rooms.gpkg"),
                                          "DOORS": str(tmp_path / "doors.gpkg"),
                                          "ADJACENCY": str(tmp_path / "adjacency.gpkg")})
    assert "Floorplan raster" in msg or "INPUT" in msg, msg
    assert "nope.tif" in msg, msg
    assert list(tmp_path.iterdir()) == []


def test_an_output_that_is_an_input_is_refused_before_running(plugin, tmp_path, office):
    """Issue 18: the room labels written over the floorplan itself would destroy it."""
    plan = tmp_path / "plan.tif"
    tio.write_raster(plan, office.free.astype(np.uint8) * 255, transform=_transform(), crs=CRS)
    before = plan.read_bytes()
    msg = _run_error("indoortopo:rooms", {"INPUT": str(plan), **SINKS, "LABELS": str(plan)})
    assert "Room labels raster (LABELS) is the input Floorplan raster (INPUT)" in msg
    assert plan.read_bytes() == before
    out = tmp_path / "h.tif"
    msg = _run_error("indoortopo:pyramid", {"INPUT": str(plan), "HEIGHT": str(out), "DEGREE": str(out)})
    assert "name the same file" in msg and "(HEIGHT)" in msg and "(DEGREE)" in msg
    assert not out.exists()


def test_toolkit_errors_name_the_parameter_label(plugin, two_rooms_tif, tmp_path):
    """The arguments a toolkit error names (free_threshold=, invert=True) are the labels the user sees."""
    msg = _run_error("indoortopo:rooms", {"INPUT": str(two_rooms_tif), "FREE_THRESHOLD": 300.0, **SINKS})
    assert 'no free pixel with "Free threshold (grey >= it is walkable)" = 300' in msg
    assert 'try "Invert (dark = walkable)" checked' in msg
    assert "free_threshold" not in msg and "invert=" not in msg
    white = tmp_path / "white.tif"
    tio.write_raster(white, np.full((20, 30), 255, np.uint8), transform=_transform(), crs=CRS)
    msg = _run_error("indoortopo:rooms", {"INPUT": str(white), "INVERT": True, **SINKS})
    assert 'try "Invert (dark = walkable)" unchecked' in msg and "invert=" not in msg
    msg = _run_error("indoortopo:rooms", {"INPUT": str(white), **SINKS})
    assert 'every pixel is free with "Free threshold (grey >= it is walkable)" = 250' in msg
    assert 'raise "Free threshold (grey >= it is walkable)"' in msg and "free_threshold" not in msg


def test_snap_tolerance_error_names_the_parameter(plugin, two_rooms_tif):
    from conftest import ORIGIN

    plan = tio.read_floorplan(two_rooms_tif)
    rows, cols = np.nonzero(plan.free)
    inside = (ORIGIN[0] + (cols[0] + 0.5) * 0.1, ORIGIN[1] - (rows[0] + 0.5) * 0.1)
    corner = (ORIGIN[0] + 0.01, ORIGIN[1] - 0.01)  # in the outer wall, farther than 0.05 from free space
    assert not plan.free[0, 0]
    msg = _run_error("indoortopo:route", {
        "INPUT": str(two_rooms_tif), "START": f"{corner[0]},{corner[1]} [{CRS}]",
        "GOAL": f"{inside[0]},{inside[1]} [{CRS}]", "SNAP_TOLERANCE": 0.05,
        "ROUTE": "TEMPORARY_OUTPUT", "SEGMENTS": "TEMPORARY_OUTPUT", "PROFILE": "TEMPORARY_OUTPUT"})
    assert 'more than "Snap tolerance (map units; default 5 px)" = 0.05' in msg
    assert 'raise "Snap tolerance (map units; default 5 px)"' in msg and "snap_tolerance" not in msg
