"""Render the rooms and doors of robot scans to PNG pictures (docs/scans/).

For every ROS map YAML given, runs ``indoortopo rooms MAP.yaml -o ... --labels
...`` (the CLI, as a user would), then draws the map (free white, unknown
grey, walls black) with each room in its own colour and every door line in
red, and writes ``OUT/<name>.png``.

Usage::

    PYTHONPATH=toolkit python scripts/render_scans.py ../shared/data/rooms/rose2-dev/wild/*.yaml -o docs/scans
"""

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import rasterio
from PIL import Image, ImageDraw

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "toolkit"))

from indoortopo import io  # noqa: E402


def render(yaml_path, out_dir, tmp):
    name = Path(yaml_path).stem
    gpkg, tif = Path(tmp) / f"{name}.gpkg", Path(tmp) / f"{name}.tif"
    run = subprocess.run([sys.executable, "-m", "indoortopo", "rooms", str(yaml_path), "-o", str(gpkg),
                          "--labels", str(tif)], capture_output=True, text=True)
    if run.returncode:
        raise SystemExit(f"{name}: indoortopo rooms failed:\n{run.stderr}")
    plan = io.read_floorplan(yaml_path)
    with rasterio.open(tif) as ds:
        labels = ds.read(1)
    rng = np.random.default_rng(7)
    colours = rng.integers(40, 230, (int(labels.max()) + 1, 3)).astype(np.uint8)
    img = np.zeros(labels.shape + (3,), np.uint8)
    img[plan.free] = 255
    if plan.unknown is not None:
        img[plan.unknown] = 200
    img[labels > 0] = colours[labels[labels > 0]]
    pic = Image.fromarray(img)
    scale = max(1, 1200 // max(labels.shape))
    pic = pic.resize((labels.shape[1] * scale, labels.shape[0] * scale), Image.NEAREST)
    draw = ImageDraw.Draw(pic)
    import geopandas as gpd

    doors = gpd.read_file(gpkg, layer="doors")
    inv = ~plan.transform
    for geom in doors.geometry:
        pts = [tuple(c * scale for c in inv * (x, y)) for x, y in geom.coords]
        draw.line(pts, fill=(255, 0, 0), width=max(1, scale))
    out = Path(out_dir) / f"{name}.png"
    pic.save(out)
    info = run.stderr.strip().splitlines()
    return out, [line.split("] ", 1)[-1] for line in info if "scan" in line or "rooms," in line]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("maps", nargs="+", help="ROS map YAML files")
    ap.add_argument("-o", "--output", default=str(ROOT / "docs" / "scans"), help="output folder")
    args = ap.parse_args(argv)
    Path(args.output).mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for m in args.maps:
            out, notes = render(m, args.output, tmp)
            print(out, "|", " | ".join(notes))
    return 0


if __name__ == "__main__":
    sys.exit(main())
