"""The five guidance examples of the README: plans of the project's own generator.

Writes docs/guidance_example_1.png ... _5.png (schematic maps) and prints the texts.

Usage: python docs/guidance_examples.py
"""

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "toolkit"))

from indoortopo import io, synthetic  # noqa: E402
from indoortopo.routing.guidance import guidance_job, write_map  # noqa: E402


def _pt(plan, row, col):
    t = plan.transform
    x, y = col + 0.5, row + 0.5
    return (t.a * x + t.b * y + t.c, t.d * x + t.e * y + t.f)


def _free_near(plan, row, col):
    rr, cc = np.nonzero(plan.free)
    i = int(np.argmin((rr - row) ** 2 + (cc - col) ** 2))
    return _pt(plan, rr[i], cc[i])


def three_offices():
    return io.floorplan_from_array(synthetic.offices_along_corridor(3), pixel_size=0.1)


def examples():
    sample = io.read_floorplan(synthetic.sample_path())
    office = synthetic.office_floor((600, 800), seed=2)
    office = io.floorplan_from_array(office.free, pixel_size=office.pixel_size)
    furnished = synthetic.office_floor((600, 800), seed=5, furniture=0.7)
    furnished = io.floorplan_from_array(furnished.free, pixel_size=furnished.pixel_size)
    corridor = three_offices()
    return [
        ("The bundled sample floor, N = 5", sample, (413001.5, 5317998.5), (413043.5, 5317971.5), [], 5,
         None),
        ("An office floor (seed 2), corner to corner, facing east, N = 5", office,
         _free_near(office, 40, 40), _free_near(office, 560, 760), [], 5, 90.0),
        ("The same route, N = 3", office, _free_near(office, 40, 40), _free_near(office, 560, 760), [], 3,
         None),
        ("A furnished office floor (seed 5) through a waypoint, N = 5", furnished,
         _free_near(furnished, 50, 700), _free_near(furnished, 550, 80), [_free_near(furnished, 300, 400)], 5,
         None),
        ("A corridor with three offices on the right", corridor, _pt(corridor, 11, 3),
         _pt(corridor, 35, 86), [], 5, None),
    ]


def main():
    for k, (title, plan, a, b, via, n, facing) in enumerate(examples(), start=1):
        res = guidance_job(plan, a, b, via=via, max_instructions=n, facing=facing)
        out = ROOT / "docs" / f"guidance_example_{k}.png"
        write_map(out, res.router, res.route, res.guidance, title=title, dpi=72)
        print(f"--- {k}. {title} ({out.name})")
        print(res.guidance.text, end="")


if __name__ == "__main__":
    main()
