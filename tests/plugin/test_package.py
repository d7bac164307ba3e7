"""The release zip, installed into a fresh QGIS profile and run with qgis_process."""

import configparser
import os
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import geopandas as gpd
import pytest

from conftest import ROOT

QGIS_PROCESS = "/usr/bin/qgis_process.bin"
ALG_IDS = ("indoortopo:rooms", "indoortopo:tree", "indoortopo:pyramid",
           "indoortopo:components", "indoortopo:evaluate")


def _version():
    cp = configparser.ConfigParser(interpolation=None)
    cp.read(ROOT / "metadata.txt", encoding="utf-8")
    return cp["general"]["version"]


@pytest.fixture(scope="module")
def plugin_zip(tmp_path_factory):
    out = tmp_path_factory.mktemp("dist")
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "build_plugin.py"),
                           "--output-dir", str(out)], capture_output=True, text=True, check=True)
    path = Path(proc.stdout.strip())
    assert path == out / f"indoortopo_qgis-{_version()}.zip"
    return path


def test_metadata_has_the_required_keys():
    cp = configparser.ConfigParser(interpolation=None)
    cp.read(ROOT / "metadata.txt", encoding="utf-8")
    g = cp["general"]
    assert g["name"] == "Indoor topology"
    assert g["qgisMinimumVersion"] == "3.22"
    assert g["hasProcessingProvider"] == "yes"
    assert g["category"] == "Analysis" and g["icon"] == "icon.png"
    for key in ("description", "about", "version", "author", "email", "repository",
                "tracker", "homepage", "tags", "changelog"):
        assert g[key].strip(), key
    assert "numba" in g["about"]


def test_zip_layout(plugin_zip):
    with zipfile.ZipFile(plugin_zip) as zf:
        names = zf.namelist()
    assert {n.split("/")[0] for n in names} == {"indoortopo_qgis"}
    for required in ("__init__.py", "metadata.txt", "icon.png", "LICENSE", "provider.py",
                     "adapter.py", "algorithms/rooms.py", "ext/indoortopo/__init__.py",
                     "ext/indoortopo/topology/jobs.py", "ext/indoortopo/io/__init__.py",
                     # the subpackages of issue 21 and the old paths' aliases
                     "ext/indoortopo/topology/__init__.py", "ext/indoortopo/routing/__init__.py",
                     "ext/indoortopo/routing/router.py", "ext/indoortopo/_aliases.py"):
        assert f"indoortopo_qgis/{required}" in names
    assert not [n for n in names if "__pycache__" in n or n.endswith((".pyc", ".nbi", ".nbc"))]


def _env(config):
    env = dict(os.environ)
    env.update(QGIS_CUSTOM_CONFIG_PATH=str(config), QT_QPA_PLATFORM="offscreen",
               # numba & co. from the venv; indoortopo must come from the zip's ext/
               PYTHONPATH=sysconfig.get_paths()["purelib"])
    return env


def _qgis_process(args, config, timeout=900):
    proc = subprocess.run([QGIS_PROCESS, *args], env=_env(config), capture_output=True,
                          text=True, timeout=timeout)
    return proc


@pytest.mark.slow
def test_installed_zip_runs_in_qgis_process(plugin_zip, tmp_path, office_tif, expected):
    # QGIS is what this suite tests: its qgis_process missing is a broken setup, not a skip
    assert os.access(QGIS_PROCESS, os.X_OK), \
        f"{QGIS_PROCESS} not found: install QGIS with 'bash scripts/setup-debian.sh'"
    config = tmp_path / "qgis-config"
    plugins = config / "profiles" / "default" / "python" / "plugins"
    plugins.mkdir(parents=True)
    with zipfile.ZipFile(plugin_zip) as zf:
        zf.extractall(plugins)

    enable = _qgis_process(["plugins", "enable", "indoortopo_qgis"], config)
    assert enable.returncode == 0, enable.stdout + enable.stderr

    listing = _qgis_process(["list"], config)
    assert listing.returncode == 0, listing.stderr
    for alg_id in ALG_IDS:
        assert alg_id in listing.stdout, listing.stdout[:2000] + listing.stderr

    out = {"ROOMS": tmp_path / "rooms.gpkg", "DOORS": tmp_path / "doors.gpkg",
           "ADJACENCY": tmp_path / "adjacency.shp"}
    run = _qgis_process(["run", "indoortopo:rooms", "--", f"INPUT={office_tif}",
                         *(f"{k}={v}" for k, v in out.items())], config)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert str(plugins / "indoortopo_qgis" / "ext" / "indoortopo") in run.stdout
    direct = expected["rooms"]
    assert f"ROOM_COUNT:\t{direct.rooms.count}" in run.stdout
    for key, name in (("ROOMS", "rooms"), ("DOORS", "doors"), ("ADJACENCY", "adjacency")):
        gdf = gpd.read_file(out[key])
        assert len(gdf) == len(direct.layers[name])
        assert gdf.crs.to_epsg() == 25832
    rooms = gpd.read_file(out["ROOMS"])
    assert rooms.area.sum() == pytest.approx(expected["plan"].free_area, rel=1e-9)

    bad = _qgis_process(["run", "indoortopo:rooms", "--", f"INPUT={tmp_path / 'missing.tif'}",
                         f"ROOMS={tmp_path / 'x.gpkg'}"], config)
    assert bad.returncode != 0
    said = bad.stdout + bad.stderr
    assert "INPUT" in said and "missing.tif" in said, said[-3000:]
    assert not (tmp_path / "x.gpkg").exists()
