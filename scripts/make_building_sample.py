"""Write the bundled two-floor sample building next to the sample floor.

Writes toolkit/indoortopo/data/sample_floor2.tif (the second floor, same
transform and CRS as sample_floor.tif), sample_connectors.geojson (stairs and
an elevator) and sample_building.yaml (the building file).  Everything is made
by indoortopo.building.sample, so it can be rebuilt at any time.
"""

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "toolkit"))

from indoortopo import io, synthetic  # noqa: E402
from indoortopo.building import sample as bs  # noqa: E402

BUILDING_YAML = """\
# The bundled two-floor sample building (written by scripts/make_building_sample.py).
# Paths are relative to this file.  See indoortopo.building for the format.
name: Sample office
walking_speed: 1.3        # m/s; converts connector costs given in seconds
floors:
  - id: F1
    level: 0
    elevation: 0.0
    raster: sample_floor.tif
  - id: F2
    level: 1
    elevation: {storey}
    raster: sample_floor2.tif
connectors: sample_connectors.geojson
"""


def main():
    b = bs.sample_building()
    data = synthetic.sample_path().parent
    tif = data / "sample_floor2.tif"
    io.write_raster(tif, b.floor2.astype("uint8") * 255, transform=synthetic.sample_transform(),
                    crs=synthetic.SAMPLE_CRS)
    gj = {"type": "FeatureCollection", "name": "sample_connectors",
          "crs": {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::25832"}},
          "features": b.connectors}
    (data / "sample_connectors.geojson").write_text(json.dumps(gj, indent=1) + "\n", encoding="utf-8")
    bs.building_path().write_text(BUILDING_YAML.format(storey=bs.STOREY), encoding="utf-8")
    print(f"wrote {tif}, {data / 'sample_connectors.geojson'}, {bs.building_path()}")


if __name__ == "__main__":
    main()
