"""Benchmark of the rooms job against scipy's chessboard distance transform.

Prints ratios measured in this run (targets from the foundation issue):

1. in memory, a 4000 x 4000 synthetic office floor of 0.05 m pixels:
   :func:`indoortopo.topology.jobs.rooms_job` with its defaults, as ``indoortopo
   rooms`` runs it (the chords of the wide openings, heights and component
   tree of the cut plan, the merge method with its speck check, rooms, doors
   and adjacency, furniture drawn in) within 1x one
   ``scipy.ndimage.distance_transform_cdt``; vectorising reported apart;
   peak memory of the job under 40 bytes per pixel;
2. end to end, ``indoortopo rooms PLAN.tif -o OUT.gpkg`` as a process within
   4x a process that only reads the raster and runs one cdt;
3. the 16 unfurnished ipa maps (../shared/data/rooms/ipa, skipped when
   absent): all of them in under 1 s of compute;
4. a cluttered robot scan of about 16 Mpx (a rose2-dev map tiled 5 x 4, with
   its unknown space; ../shared/data/rooms/rose2-dev): the rooms job (as a
   scan: turned upright, ray fragments) within 2 x one cdt of the same plan;
5. every ipa plan (unfurnished and furnished) and the 29 rose2-dev maps
   through the rooms job: under 3 s of compute in all.

Usage: python benchmarks/rooms.py [--size 4000] [--repeat 15]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from affine import Affine
from scipy import ndimage

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "toolkit"))

from indoortopo.topology import _furniture, _openings  # noqa: E402
from indoortopo import io, synthetic  # noqa: E402
from indoortopo.topology.pyramid import contraction_pyramid  # noqa: E402
from indoortopo.topology.jobs import rooms_job  # noqa: E402
from indoortopo.topology.rooms import segment_rooms  # noqa: E402
from indoortopo.topology.tree import component_tree  # noqa: E402
from indoortopo.topology.vector import room_layers  # noqa: E402

IPA = ROOT.parent / "shared" / "data" / "rooms" / "ipa"
ROSE2 = ROOT.parent / "shared" / "data" / "rooms" / "rose2-dev"
PIXEL_SIZE = 0.05  # of the synthetic plan and of the ipa maps


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def job(free):
    """The rooms job as ``indoortopo rooms`` runs it on a plan of 0.05 m pixels (vectorising apart).

    Its defaults there cut the wide openings and segment the cut plan, so the
    plan's own tree (``RoomsResult.tree``, built on demand) is not part of it.
    """
    return rooms_job(io.floorplan_from_array(free, pixel_size=PIXEL_SIZE)).rooms


def _heights(free):
    p = contraction_pyramid(free)
    p.height  # noqa: B018 - computed on first use
    return p


def cdt(free):
    return ndimage.distance_transform_cdt(free, metric="chessboard")


_MEMORY_CHILD = """
import sys, numpy as np
sys.path.insert(0, {toolkit!r})
from indoortopo import io, synthetic
from indoortopo.topology.jobs import rooms_job
free = io.floorplan_from_array(synthetic.office_floor(({n}, {n}), seed=1).free, pixel_size=0.05)
small = io.floorplan_from_array(synthetic.office_floor((300, 300), seed=1).free, pixel_size=0.05)
rooms_job(small)
import gc; gc.collect()
def status(key):
    with open('/proc/self/status') as fh:
        for line in fh:
            if line.startswith(key):
                return int(line.split()[1]) * 1024
# reset the peak (VmHWM) to the current size, so that the generator's
# temporaries above do not count: see proc(5), /proc/pid/clear_refs
with open('/proc/self/clear_refs', 'w') as fh:
    fh.write('5')
base = status('VmRSS')
result = rooms_job(free)
print(base, status('VmHWM'))
"""


def memory(n):
    code = _MEMORY_CHILD.format(toolkit=str(ROOT / "toolkit"), n=n)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    base, peak = map(int, out.stdout.split())
    return (peak - base) / (n * n)


def end_to_end(free, tmp):
    tif = Path(tmp) / "plan.tif"
    io.write_raster(tif, free.astype(np.uint8) * 255,
                    transform=Affine(0.05, 0, 413000, 0, -0.05, 5318000), crs="EPSG:25832")
    reference = (
        "import rasterio, numpy as np\nfrom scipy import ndimage\n"
        f"with rasterio.open({str(tif)!r}) as ds: a = ds.read(1) >= 250\n"
        "ndimage.distance_transform_cdt(a, metric='chessboard')\n"
    )
    ref_cmd = [sys.executable, "-c", reference]
    env = dict(os.environ, PYTHONPATH=str(ROOT / "toolkit"))
    ours_cmd = [sys.executable, "-m", "indoortopo", "rooms", str(tif), "-o", str(Path(tmp) / "out.gpkg"), "-q"]
    subprocess.run(ours_cmd, check=True, env=env)  # warm the numba cache

    def timed(cmd):
        t = time.perf_counter()
        subprocess.run(cmd, check=True, env=env)
        return time.perf_counter() - t

    return min(timed(ref_cmd) for _ in range(2)), min(timed(ours_cmd) for _ in range(2))


def ipa_maps(repeat):
    maps = sorted(p for p in IPA.glob("*.png") if not p.stem.endswith(("_furnitures", "_gt_segmentation")))
    plans = [io.read_floorplan(p).free for p in maps]
    total, _ = best(lambda: [job(f) for f in plans], repeat)  # 0.05 m pixels, as documented
    return len(plans), sum(f.size for f in plans), total


def scan_job(plan):
    """The rooms job on a scan (a Floorplan with its unknown mask), vectorising apart."""
    return rooms_job(plan).rooms


def tiled_scan(reps=(5, 4)):
    """A rose2-dev map tiled ``reps`` times, as one Floorplan of 0.05 m pixels with its unknown space."""
    fp = io.read_floorplan(ROSE2 / "ubremen_map13.png")
    free = np.tile(fp.free, reps)
    unknown = np.tile(fp.unknown, reps)
    base = io.floorplan_from_array(free, pixel_size=PIXEL_SIZE)
    return io.Floorplan(base.free, base.transform, None, "tiled scan", unknown)


def all_maps(repeat):
    plans = [io.read_floorplan(p) for p in sorted(IPA.glob("*.png")) if not p.stem.endswith("_gt_segmentation")]
    plans += [io.read_floorplan(p) for p in sorted(ROSE2.glob("*_map*.png")) if not p.stem.endswith("_gt_colored")]
    plans = [io.Floorplan(p.free, io.floorplan_from_array(p.free, pixel_size=PIXEL_SIZE).transform, None, p.source,
                          p.unknown) for p in plans]
    total, _ = best(lambda: [scan_job(p) for p in plans], repeat)
    return len(plans), sum(p.free.size for p in plans), total


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=4000)
    ap.add_argument("--repeat", type=int, default=15, help="pairs of cdt and job runs (the box is noisy: more pairs, steadier bests)")
    ap.add_argument("--json", help="also write the figures to this JSON file")
    args = ap.parse_args()
    n = args.size
    free = synthetic.office_floor((n, n), seed=1).free
    job(synthetic.office_floor((300, 300), seed=1).free)  # warm-up (numba compile or cache load)
    # cdt and the job alternate, so that both see the same state of a shared
    # machine; the ratio is of the best runs and, as a check, the median of
    # the ratios of the pairs.
    pairs = [(best(lambda: cdt(free), 1)[0], best(lambda: job(free), 1)) for _ in range(args.repeat)]
    t_cdt = min(c for c, _ in pairs)
    t_job = min(j for _, (j, _) in pairs)
    rooms = pairs[-1][1][1]
    median_ratio = float(np.median([j / c for c, (j, _) in pairs]))
    # the stages of the job: the chord search, then heights, tree and rooms of the cut plan
    t_cut, (cut, _) = best(lambda: _openings.cut_openings(free, pixel_size=PIXEL_SIZE), args.repeat)
    t_h, p = best(lambda: _heights(cut), args.repeat)
    t_tree, tree = best(lambda: component_tree(p), args.repeat)
    t_rooms, _ = best(lambda: segment_rooms(p, tree=tree, pixel_size=PIXEL_SIZE, openings=False,
                                            furniture=False), args.repeat)
    t_furn, _ = best(lambda: _furniture.assign_furniture(rooms.labels, free, pixel_size=PIXEL_SIZE),
                     args.repeat)
    t_vec, layers = best(lambda: room_layers(rooms, transform=Affine(0.05, 0, 0, 0, -0.05, 0), crs=None), 1)
    res = {"size": n, "rooms": rooms.count, "doors": rooms.doors.count, "tree_nodes": tree.n_nodes,
           "cdt_s": t_cdt, "job_s": t_job, "job_over_cdt": t_job / t_cdt, "median_paired_ratio": median_ratio,
           "openings_s": t_cut, "height_s": t_h, "tree_s": t_tree, "rooms_s": t_rooms,
           "furniture_s": t_furn, "vectorise_s": t_vec}
    print(f"plan {n} x {n}: {rooms.count} rooms, {rooms.doors.count} doors, {tree.n_nodes} tree nodes")
    print(f"  one distance_transform_cdt      {t_cdt:7.3f} s")
    print(f"  rooms job in memory             {t_job:7.3f} s  = {t_job / t_cdt:.2f} x cdt   (target <= 1; "
          f"median of {args.repeat} paired runs {median_ratio:.2f} x)")
    print(f"    chords {t_cut:.3f} s; of the cut plan: heights {t_h:.3f} s, tree {t_tree:.3f} s, "
          f"rooms+doors (merge, specks) {t_rooms:.3f} s; furniture {t_furn:.3f} s")
    print(f"  vectorising (rooms, doors, adjacency) {t_vec:.3f} s = {t_vec / t_cdt:.2f} x cdt")
    bpp = memory(n)
    res["bytes_per_pixel"] = bpp
    print(f"  peak memory of the job          {bpp:7.1f} bytes per pixel        (target < 40)")
    with tempfile.TemporaryDirectory() as tmp:
        t_ref, t_ours = end_to_end(free, tmp)
    res.update(e2e_reference_s=t_ref, e2e_ours_s=t_ours, e2e_ratio=t_ours / t_ref)
    print(f"  end to end: read+cdt process {t_ref:.2f} s, indoortopo rooms {t_ours:.2f} s "
          f"= {t_ours / t_ref:.2f} x   (target <= 4)")
    if IPA.is_dir():
        count, pixels, total = ipa_maps(args.repeat)
        res.update(ipa_maps=count, ipa_total_s=total)
        print(f"ipa maps: {count} unfurnished maps, {pixels / 1e6:.1f} Mpx, rooms job {total:.3f} s in all "
              f"(target < 1 s)")
    else:
        print(f"ipa maps: skipped ({IPA} not found)")
    if ROSE2.is_dir():
        scan = tiled_scan()
        scan_job(io.Floorplan(scan.free[:600, :900].copy(), scan.transform, None, "warm",
                              scan.unknown[:600, :900].copy()))  # warm the scan kernels
        reps = max(3, args.repeat // 3)
        pairs = [(best(lambda: cdt(scan.free), 1)[0], best(lambda: scan_job(scan), 1)) for _ in range(reps)]
        t_cdt = min(c for c, _ in pairs)
        t_scan = min(j for _, (j, _) in pairs)
        r = pairs[-1][1][1]
        res.update(scan_mpx=scan.free.size / 1e6, scan_cdt_s=t_cdt, scan_job_s=t_scan, scan_over_cdt=t_scan / t_cdt)
        print(f"scan {scan.shape[0]} x {scan.shape[1]} (ubremen_map13 tiled 5 x 4): {r.count} rooms, "
              f"{r.doors.count} doors; cdt {t_cdt:.3f} s, rooms job {t_scan:.3f} s = {t_scan / t_cdt:.2f} x cdt "
              f"(target <= 2)   [{r.notes}]")
        count, pixels, total = all_maps(max(1, args.repeat // 5))
        res.update(all_maps=count, all_maps_s=total)
        print(f"all maps: {count} ipa and rose2-dev plans, {pixels / 1e6:.1f} Mpx, rooms job {total:.3f} s in all "
              f"(target < 3 s)")
    else:
        print(f"scans: skipped ({ROSE2} not found)")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
