"""Benchmark of indoortopo.routing: Moving AI correctness and speed against scipy.

Prints, from one run (targets from the routing issue):

1. Moving AI (../shared/data/paths/movingai, skipped when absent): every
   scenario of every map routed with ``weighting="plain"`` and no corner
   cutting; lengths compared with the optimal lengths within the printed
   precision (one unit of the last printed decimal, and at least 1e-9
   relative, the precision the 8-decimal files carry).  Mismatches are
   printed; expected: none.  Also counts the scenarios that agree to half a
   unit of the last decimal (exact rounding), with the diagnosis for the rest.
2. Speed on synthetic office floors of 2000 x 2000 and 4000 x 4000: the
   height-weighted query on a prepared router against
   ``scipy.sparse.csgraph.dijkstra`` on a prebuilt CSR graph of the same
   weights, corner to corner (nearly every pixel settled) and random pairs;
   target: at most 0.3x.  And preparing a router (pyramid included) against
   building the CSR graph (pyramid excluded); target: less.

Usage: python benchmarks/routing.py [--sizes 2000 4000] [--pairs 5] [--skip-movingai]
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "toolkit"))

from indoortopo import io, synthetic  # noqa: E402
from indoortopo.topology.pyramid import contraction_pyramid  # noqa: E402
from indoortopo.routing import Router  # noqa: E402

MOVINGAI = ROOT.parent / "shared" / "data" / "paths" / "movingai"


def read_scenarios(path):
    """(sx, sy, gx, gy, optimal, decimals) of every scenario of a .scen file."""
    out = []
    with open(path) as fh:
        for line in fh:
            f = line.split()
            if len(f) < 9 or f[0] == "version":
                continue
            text = f[-1]
            decimals = len(text.split(".")[1]) if "." in text else 0
            sx, sy, gx, gy = (int(v) for v in f[-5:-1])
            out.append((sx, sy, gx, gy, float(text), decimals))
    return out


def movingai():
    if not MOVINGAI.is_dir():
        print(f"Moving AI: skipped ({MOVINGAI} is absent)")
        return 0
    total_bad = total = total_half = 0
    for m in sorted(MOVINGAI.glob("*.map")):
        plan = io.read_floorplan(m)
        router = Router(plan, weighting="plain")
        scen = read_scenarios(Path(str(m) + ".scen"))
        bad, half, t0 = 0, 0, time.perf_counter()
        worst = 0.0
        for sx, sy, gx, gy, opt, dec in scen:
            if (sx, sy) == (gx, gy):
                length = 0.0
            else:
                length = router.route((sx + 0.5, sy + 0.5), (gx + 0.5, gy + 0.5)).length
            err = abs(length - opt)
            ulp = 10.0 ** -dec
            worst = max(worst, err / ulp)
            half += err <= 0.5 * ulp + 1e-12
            if err > max(ulp, 1e-9 * opt) + 1e-12:
                bad += 1
                print(f"  MISMATCH {m.name}: ({sx}, {sy}) -> ({gx}, {gy}) optimal {opt} got {length!r}")
        dt = time.perf_counter() - t0
        print(f"Moving AI {m.name:22s} {plan.shape[0]:4d} x {plan.shape[1]:<4d} {len(scen):6d} scenarios "
              f"{bad} mismatches (exact rounding: {half}/{len(scen)}, worst {worst:.3f} of the last "
              f"digit)  {dt:6.1f} s, {1e3 * dt / max(len(scen), 1):.2f} ms/query")
        total_bad += bad
        total += len(scen)
        total_half += half
    print(f"Moving AI total: {total} scenarios, {total_bad} mismatches (expected none); "
          f"{total_half} agree to half a unit of the last digit - the rest are files printed "
          "with 5 decimals from a float32 sqrt(2) (1.41421354) and the 8-decimal Berlin file's "
          "~1e-10 relative error")
    return total_bad


def csr_graph(height, step):
    """CSR matrix of the 8-connected, no-corner-cutting grid with w / (h_i + h_j) weights."""
    from scipy.sparse import csr_matrix

    rows, cols = height.shape
    free = height > 0
    index = np.full(height.shape, -1, dtype=np.int64)
    index[free] = np.arange(int(free.sum()))
    src, dst, wt = [], [], []
    # E, S, SE, SW; each both ways
    for dr, dc, w in ((0, 1, step[2]), (1, 0, step[4]), (1, 1, step[3]), (1, -1, step[5])):
        r0, r1 = 0, rows - dr
        c0, c1 = max(0, -dc), cols - max(0, dc)
        a = (slice(r0, r1), slice(c0, c1))
        b = (slice(r0 + dr, r1 + dr), slice(c0 + dc, c1 + dc))
        ok = free[a] & free[b]
        if dr and dc:  # no corner cutting: both orthogonal neighbours free
            ok &= free[(slice(r0, r1), slice(c0 + dc, c1 + dc))] & free[(slice(r0 + dr, r1 + dr), slice(c0, c1))]
        i, j = index[a][ok], index[b][ok]
        weight = w / (height[a][ok] + height[b][ok])
        src += [i, j]
        dst += [j, i]
        wt += [weight, weight]
    n = int(free.sum())
    g = csr_matrix((np.concatenate(wt), (np.concatenate(src), np.concatenate(dst))), shape=(n, n))
    return g, index


def corner_pair(free):
    rr, cc = np.nonzero(free)
    a = int(np.argmin(rr + cc))
    b = int(np.argmax(rr + cc))
    return (rr[a], cc[a]), (rr[b], cc[b])


def speed(size, pairs, seed):
    from scipy.sparse.csgraph import dijkstra

    print(f"\n== synthetic office floor {size} x {size} (furniture 0.3, pillars 0.5) ==")
    plan = synthetic.office_floor((size, size), seed=seed, furniture=0.3, pillars=0.5)
    fp = io.floorplan_from_array(plan.free, pixel_size=plan.pixel_size)
    n_free = int(plan.free.sum())
    t = time.perf_counter()
    router = Router(fp, weighting="height")
    t_prep = time.perf_counter() - t
    pyr = router.pyramid
    t = time.perf_counter()
    graph, index = csr_graph(pyr.height, router.step_length)
    t_csr = time.perf_counter() - t
    print(f"free pixels {n_free}, levels {pyr.levels}; prepare router {t_prep:.2f} s "
          f"(pyramid included) vs build CSR {t_csr:.2f} s (pyramid excluded): ratio "
          f"{t_prep / t_csr:.2f} (target < 1)")

    def xy(rc):
        return tuple(float(v) for v in np.asarray(
            [fp.transform.c + (rc[1] + 0.5) * fp.transform.a, fp.transform.f + (rc[0] + 0.5) * fp.transform.e]))

    rng = np.random.default_rng(seed)
    rr, cc = np.nonzero(plan.free)
    queries = [("corner-to-corner", *corner_pair(plan.free))]
    for k in range(pairs):
        i, j = rng.integers(0, rr.size, 2)
        queries.append((f"random {k + 1}", (rr[i], cc[i]), (rr[j], cc[j])))
    router.route(xy(queries[0][1]), xy(queries[0][2]))  # warm up (compile / page in)
    rows_out = []
    for name, a, b in queries:
        t = time.perf_counter()
        route = router.route(xy(a), xy(b))
        t_ours = time.perf_counter() - t
        t = time.perf_counter()
        dist = dijkstra(graph, indices=int(index[a]), directed=True)
        t_sp = time.perf_counter() - t
        d_sp = float(dist[index[b]])
        t = time.perf_counter()
        dijkstra(graph, indices=int(index[a]), directed=True, limit=d_sp * (1 + 1e-9))
        t_lim = time.perf_counter() - t
        same = abs(route.cost - d_sp) <= 1e-9 * max(d_sp, 1.0)
        rows_out.append((t_ours / t_sp, t_ours / t_lim))
        print(f"{name:17s} ours {t_ours:6.3f} s ({route.settled:8d} settled, "
              f"{1e9 * t_ours / max(route.settled, 1):5.1f} ns/px)  scipy {t_sp:6.3f} s -> ratio "
              f"{t_ours / t_sp:.2f}; scipy with limit=cost {t_lim:6.3f} s -> ratio {t_ours / t_lim:.2f}; "
              f"cost equal: {same}")
    r = np.array(rows_out)
    print(f"{size} x {size}: ratio vs scipy corner-to-corner {r[0, 0]:.2f}, random pairs median "
          f"{np.median(r[1:, 0]) if len(r) > 1 else float('nan'):.2f} (target <= 0.3); "
          f"vs scipy with a distance limit: {r[0, 1]:.2f} / {np.median(r[1:, 1]) if len(r) > 1 else float('nan'):.2f}")
    return r


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[2000, 4000])
    ap.add_argument("--pairs", type=int, default=5, help="random pairs per plan")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--skip-movingai", action="store_true")
    args = ap.parse_args(argv)
    bad = 0 if args.skip_movingai else movingai()
    for size in args.sizes:
        speed(size, args.pairs, args.seed)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
