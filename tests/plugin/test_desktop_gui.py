"""The real QGIS desktop window: the packaged plugin run on the sample, under Xvfb.

The release zip (scripts/build_plugin.py) is installed into a fresh profile and
enabled with ``qgis_process.bin plugins enable``; ``qgis.bin --code
desktop_script.py`` then runs *Rooms and doors* and *Shortest path* with
``processing.runAndLoadResults`` on the bundled sample, records the layer tree
and the renderers and saves a screenshot of the main window.  The X server
(Debian's ``xvfb``) is started and stopped here.
"""

import json
import os
import shutil
import subprocess
import sysconfig
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT
from test_package import QGIS_PROCESS, plugin_zip  # noqa: F401 (a fixture)

QGIS = "/usr/bin/qgis.bin"  # /usr/bin/qgis is a shell wrapper around it
XVFB = "/usr/bin/Xvfb"
SCRIPT = Path(__file__).with_name("desktop_script.py")
SAMPLE = ROOT / "toolkit" / "indoortopo" / "data" / "sample_floor.tif"
SCREENSHOT = ROOT / "docs" / "qgis_desktop.png"

#: Top to bottom, as a map is read (the profile table draws nothing and stays on top).
EXPECTED_TREE = ["Height profile", "Route", "Route segments", "Room adjacency", "Doors",
                 "Rooms", "floorplan"]


@pytest.fixture
def xvfb():
    """A private X display (the number Xvfb picks itself); stopped after the test."""
    assert os.access(XVFB, os.X_OK), \
        f"{XVFB} not found: install it with 'bash scripts/setup-debian.sh' (Debian package xvfb)"
    read, write = os.pipe()
    proc = subprocess.Popen([XVFB, "-displayfd", str(write), "-screen", "0", "1280x800x24",
                             "-nolisten", "tcp"], pass_fds=(write,),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write)
    with os.fdopen(read) as fh:
        display = fh.readline().strip()
    assert display, "Xvfb did not start"
    yield f":{display}"
    proc.terminate()
    proc.wait(timeout=30)


def _ends():
    """Start and goal (map coordinates) in two far-apart rooms of the sample."""
    from indoortopo import io

    plan = io.read_floorplan(SAMPLE)
    t = plan.transform
    rr, cc = np.nonzero(plan.free)
    ends = []
    for near in ((0.2, 0.15), (0.8, 0.85)):
        r0, c0 = near[0] * plan.free.shape[0], near[1] * plan.free.shape[1]
        i = int(np.argmin((rr - r0) ** 2 + (cc - c0) ** 2))
        ends.append((t.c + (cc[i] + 0.5) * t.a, t.f + (rr[i] + 0.5) * t.e))
    return ends


def _pixels(path):
    """The screenshot as an (h, w, 3) uint8 array (read with Qt)."""
    from qgis.PyQt.QtGui import QImage

    img = QImage(str(path)).convertToFormat(QImage.Format_RGB888)
    assert not img.isNull(), path
    ptr = img.constBits()
    ptr.setsize(img.sizeInBytes())
    raw = np.frombuffer(ptr, np.uint8).reshape(img.height(), img.bytesPerLine())
    return raw[:, :img.width() * 3].reshape(img.height(), img.width(), 3).copy()


def _near(pixels, colour, tol=40):
    rgb = np.array([int(colour[i:i + 2], 16) for i in (1, 3, 5)])
    return int((np.abs(pixels.astype(int) - rgb).sum(axis=2) <= tol).sum())


@pytest.mark.slow
def test_desktop_window_shows_styled_results_in_map_order(plugin_zip, xvfb, tmp_path):  # noqa: F811
    from indoortopo_qgis import styles

    # A fresh profile, at the same place every run and with the files' own times, so numba's
    # on-disk cache (NUMBA_CACHE_DIR) serves the vendored kernels after the first run.
    config = ROOT / ".cache" / "qgis-desktop-profile"
    shutil.rmtree(config, ignore_errors=True)
    plugins = config / "profiles" / "default" / "python" / "plugins"
    plugins.mkdir(parents=True)
    with zipfile.ZipFile(plugin_zip) as zf:
        zf.extractall(plugins)
        for info in zf.infolist():
            stamp = time.mktime(info.date_time + (0, 0, -1))
            os.utime(plugins / info.filename, (stamp, stamp))
    runtime = tmp_path / "runtime"
    runtime.mkdir(mode=0o700)
    env = {k: v for k, v in os.environ.items() if k not in ("QT_QPA_PLATFORM", "PYTHONPATH")}
    env.update(QGIS_CUSTOM_CONFIG_PATH=str(config), XDG_RUNTIME_DIR=str(runtime),
               # numba & co. from the venv; indoortopo must come from the zip's ext/
               PYTHONPATH=sysconfig.get_paths()["purelib"])
    enable = subprocess.run([QGIS_PROCESS, "plugins", "enable", "indoortopo_qgis"],
                            env={**env, "QT_QPA_PLATFORM": "offscreen"}, capture_output=True,
                            text=True, timeout=300)
    assert enable.returncode == 0, enable.stdout + enable.stderr

    out = tmp_path / "out"
    out.mkdir()
    (a, b) = _ends()
    env.update(DISPLAY=xvfb, INDOORTOPO_GUI_OUT=str(out),
               INDOORTOPO_GUI_ARGS=json.dumps({"sample": str(SAMPLE), "start": a, "goal": b}))
    run = subprocess.run([QGIS, "--nologo", "--noversioncheck", "--profiles-path", str(config),
                          "--code", str(SCRIPT)], env=env, capture_output=True, text=True,
                         timeout=1800)
    result_file = out / "result.json"
    assert result_file.exists(), f"exit {run.returncode}\n{run.stdout[-3000:]}\n{run.stderr[-3000:]}"
    result = json.loads(result_file.read_text())
    assert "error" not in result, result.get("error")
    assert run.returncode == 0, run.stderr[-3000:]

    # the packaged plugin, enabled in the fresh profile, with its vendored toolkit
    assert result["plugin_loaded"]
    assert result["plugin_file"].startswith(str(plugins / "indoortopo_qgis"))
    assert result["toolkit_file"].startswith(str(plugins / "indoortopo_qgis" / "ext"))
    assert result["tree"] == EXPECTED_TREE

    shot = Path(result["screenshot"])
    if os.environ.get("INDOORTOPO_UPDATE_SCREENSHOT"):
        shutil.copyfile(shot, SCREENSHOT)

    layers = result["layers"]
    assert layers["Rooms"]["style"] == "rooms" and layers["Rooms"]["renderer"] == "categorizedSymbol"
    assert layers["Rooms"]["field"] == "room_id"
    assert layers["Rooms"]["categories"] == layers["Rooms"]["features"] > 5
    assert (layers["Doors"]["style"], layers["Doors"]["colours"]) == ("doors", ["#e31a1c"])
    assert (layers["Room adjacency"]["style"], layers["Room adjacency"]["colours"]) == \
        ("adjacency", ["#1f3d7a"])
    assert (layers["Route"]["style"], layers["Route"]["colours"]) == \
        ("route", ["#ffffff", styles.ROUTE_COLOUR])
    assert layers["Route segments"]["style"] == "segments"

    # the screenshot shows a map: many colours, the route and the doors drawn
    px = _pixels(shot)
    assert px.shape[0] >= 600 and px.shape[1] >= 1000
    assert len(np.unique(px.reshape(-1, 3), axis=0)) > 200
    assert _near(px, styles.ROUTE_COLOUR) > 200
    assert _near(px, "#e31a1c") > 50
    # every algorithm's dialog at the default size (688 x 523): labels fit, no sideways scrolling
    assert len(result["dialogs"]) >= 15
    assert {alg: why for alg, why in result["dialogs"].items() if why} == {}
