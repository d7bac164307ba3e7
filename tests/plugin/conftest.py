"""Fixtures of the QGIS plugin tests (run inside real QGIS via pytest-qgis).

Run with ``make test-qgis`` (headless QGIS 3.22, the Debian venv,
PYTHONPATH=toolkit).  The plugin package is imported from plugin/.
"""

import sys
from pathlib import Path

import numpy as np
import pytest
from affine import Affine

ROOT = Path(__file__).resolve().parents[2]
#: Run inside the QGIS desktop by test_desktop_gui.py (needs ``iface``), not a test module.
collect_ignore = ["desktop_script.py"]
for extra in (ROOT / "plugin", Path("/usr/share/qgis/python/plugins")):
    if extra.is_dir() and str(extra) not in sys.path:
        sys.path.insert(0, str(extra))

from indoortopo import io as tio  # noqa: E402
from indoortopo import synthetic  # noqa: E402

CRS = "EPSG:25832"
PIXEL = 0.05
#: Upper-left corner of the test plans (UTM 32N, somewhere in Germany).
ORIGIN = (500000.0, 5700000.0)


def _transform(pixel=PIXEL):
    return Affine(pixel, 0.0, ORIGIN[0], 0.0, -pixel, ORIGIN[1])


@pytest.fixture(scope="session")
def plugin(qgis_processing):
    """The plugin as QGIS would load it, with the provider registered."""
    from qgis.core import QgsApplication

    import indoortopo_qgis

    plug = indoortopo_qgis.classFactory(None)
    plug.initProcessing()
    assert QgsApplication.processingRegistry().providerById("indoortopo") is not None
    yield plug
    plug.unload()


@pytest.fixture(scope="session")
def office():
    """A synthetic office floor (300 x 400 px) with its ground truth."""
    return synthetic.office_floor((300, 400), seed=1)


@pytest.fixture(scope="session")
def data_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("plugin-data")


@pytest.fixture(scope="session")
def office_tif(office, data_dir):
    """The office floor as a uint8 GeoTIFF (255 = free), EPSG:25832, 5 cm pixels."""
    path = data_dir / "office.tif"
    tio.write_raster(path, office.free.astype(np.uint8) * 255, transform=_transform(), crs=CRS)
    return path


@pytest.fixture(scope="session")
def office_truth_tif(office, data_dir):
    """Ground-truth labels of the office floor as an Int32 GeoTIFF."""
    path = data_dir / "office_truth.tif"
    tio.write_raster(path, np.asarray(office.labels, dtype=np.int32), transform=_transform(),
                     crs=CRS)
    return path


@pytest.fixture(scope="session")
def two_rooms_tif(data_dir):
    plan = synthetic.two_rooms_and_door()
    path = data_dir / "two_rooms.tif"
    tio.write_raster(path, plan.free.astype(np.uint8) * 255, transform=_transform(0.1), crs=CRS)
    return path


@pytest.fixture(scope="session")
def expected(office_tif):
    """What the toolkit gives when called directly on the same file."""
    from indoortopo.topology.jobs import pyramid_job, rooms_job

    plan = tio.read_floorplan(office_tif)
    return {"plan": plan, "rooms": rooms_job(plan), "pyramid": pyramid_job(plan, tau=12)}
