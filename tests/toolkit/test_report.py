"""indoortopo.stats.report: the HTML hotspot report, checked in headless Chromium, and map exports."""

import base64
import html
import re
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest
from affine import Affine

from indoortopo import io, stats
from indoortopo.stats import report
from indoortopo.errors import OutputPathError
from indoortopo.topology.jobs import rooms_job

from test_stats import CRS, events_in, grid_plan

CHROMIUM = Path("/usr/bin/chromium")


@pytest.fixture(scope="module")
def result():
    plan = io.floorplan_from_array(grid_plan(), transform=Affine(0.1, 0, 500000, 0, -0.1, 5700000),
                                   crs=CRS)
    layers = rooms_job(plan).layers
    rooms = layers["rooms"]
    c = rooms.geometry.centroid
    r = np.floor((5700000 - c.y) / 2.2).astype(int).to_numpy()
    k = np.floor((c.x - 500000) / 2.2).astype(int).to_numpy()
    per = np.where(abs(r - 2) + abs(k - 3) <= 1, 30, 3)
    ev = events_in(rooms, per, np.random.default_rng(1))
    return stats.hotspots(layers, ev, permutations=9999, seed=0, fdr=True, grid=1.1,
                          provenance={"events_file": "events.gpkg"})


def test_report_is_self_contained_with_every_part(result, tmp_path):
    path = report.write_report(result, tmp_path / "r.html")
    text = path.read_text(encoding="utf-8")
    assert "<script" not in text and "http://" not in text and "https://" not in text
    imgs = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', text)
    assert len(imgs) == 3  # Gi* + grid, LISA, Moran scatter
    assert all(base64.b64decode(i)[:8] == b"\x89PNG\r\n\x1a\n" for i in imgs)
    words = html.unescape(text)
    for part in ("Hot and cold spots", "LISA", "Significant rooms", "Global statistics",
                 "Moran's I", "Geary's C", "Method and parameters", "Inputs", "events.gpkg",
                 "EPSG:25832", "Benjamini-Hochberg", "regular grid"):
        assert part in words, part
    hot = ", ".join(map(str, result.gi.hot()))
    assert hot and f"(room {hot})" in text


def test_map_exports_and_bad_paths(result, tmp_path):
    png = report.save_maps(result, tmp_path / "maps.png")
    pdf = report.save_maps(result, tmp_path / "maps.pdf")
    assert png.read_bytes()[:4] == b"\x89PNG" and pdf.read_bytes()[:4] == b"%PDF"
    with pytest.raises(OutputPathError, match=r"must end in \.png or \.pdf"):
        report.save_maps(result, tmp_path / "maps.svg")
    with pytest.raises(OutputPathError, match="does not exist"):
        report.write_report(result, tmp_path / "nope" / "r.html")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["maps.pdf", "maps.png"]


def _chromium(*args, timeout=120):
    with tempfile.TemporaryDirectory() as profile:
        return subprocess.run(
            [str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
             "--no-first-run", "--disable-background-networking", "--disable-component-update",
             "--disable-sync", f"--user-data-dir={profile}", *args],
            capture_output=True, text=True, timeout=timeout)


@pytest.mark.slow
@pytest.mark.skipif(not CHROMIUM.exists(), reason="needs Debian's chromium (/usr/bin/chromium): "
                    "apt-get install -y --no-install-recommends chromium")
def test_report_renders_in_headless_chromium(result, tmp_path):
    page = report.write_report(result, tmp_path / "r.html")
    dom = _chromium("--dump-dom", "--virtual-time-budget=5000", page.as_uri())
    assert dom.returncode == 0, dom.stderr[-2000:]
    assert "Global statistics" in dom.stdout
    assert dom.stdout.count("data:image/png;base64,") == 3
    assert "Uncaught" not in dom.stderr and "SyntaxError" not in dom.stderr
    shot = tmp_path / "shot.png"
    run = _chromium(f"--screenshot={shot}", "--window-size=1200,1600", "--hide-scrollbars",
                    page.as_uri())
    assert run.returncode == 0 and shot.is_file(), run.stderr[-2000:]
    import matplotlib.image as mpimg
    img = mpimg.imread(str(shot))[..., :3]
    assert img.shape[:2] == (1600, 1200)
    # not blank: the map's red/blue hot and cold colours are on screen
    red = (img[..., 0] > 0.7) & (img[..., 1] < 0.35) & (img[..., 2] < 0.35)
    assert red.sum() > 500
    assert img.std() > 0.05
