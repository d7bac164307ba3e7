"""Benchmark of indoortopo.routing.alternatives: quality per method and speed against one query.

Prints, from one run (targets from the alternative-routes issue):

1. Quality: on the unfurnished ipa maps (../shared/data/rooms/ipa, skipped
   when absent) and on synthetic plans with loops (``corridor_loop`` with
   two corridors and narrow doors, and ``office_floor``), for random
   start/goal pairs in different rooms, per method: routes found that are
   distinct by the default rule (K = 3 asked), their mean stretch (cost ratio) and sharing with
   the optimal route, the share of them passing the strict T-test, the
   searches used (penalty: iterations up to the last kept route; plateau:
   the plateaus within the bound, i.e. candidates) and the time per query.
   For the penalty methods also, with a fixed budget of 12 searches (no
   early stop): the routes found ("in 12") and the search that found the
   last of them ("iters").
   The paper's claims: the topology-aware penalty finds K distinct
   alternatives in fewer iterations than the plain one; the height-scaled
   plateau gives fewer, more regular candidates than the plain one.
2. Speed: K = 3 on a 2000 x 2000 grid of blocks and corridors (every
   corridor segment a room, so three room-distinct routes exist), time of one alternatives
   query / time of one shortest-path query on the same prepared router
   (median over pairs, least of 3 runs each), also the pixels settled
   (all searches of the query, the T-test included) / those of the one query;
   target <= 4.

Usage: python benchmarks/alternatives.py [--pairs 10] [--size 2000] [--skip-ipa] [--json out.json]
"""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "toolkit"))

from indoortopo import io, synthetic  # noqa: E402
from indoortopo.routing.alternatives import METHODS, alternatives  # noqa: E402
from indoortopo.routing import Router  # noqa: E402

IPA = ROOT.parent / "shared" / "data" / "rooms" / "ipa"


def pairs(router, n, rng, min_dist=0.25):
    """Random (start, goal) map points at pixel centres in different rooms, far apart."""
    lab = router.rooms.labels
    rr, cc = np.nonzero(lab > 0)
    rows, cols = lab.shape
    out = []
    tries = 0
    while len(out) < n and tries < 50 * n:
        tries += 1
        i, j = rng.integers(rr.size, size=2)
        if lab[rr[i], cc[i]] == lab[rr[j], cc[j]]:
            continue
        if np.hypot(rr[i] - rr[j], cc[i] - cc[j]) < min_dist * max(rows, cols):
            continue
        if router.parts[rr[i], cc[i]] != router._parts[rr[j], cc[j]]:
            continue
        t = router.transform
        pt = lambda r, c: (t.a * (c + 0.5) + t.b * (r + 0.5) + t.c, t.d * (c + 0.5) + t.e * (r + 0.5) + t.f)
        out.append((pt(rr[i], cc[i]), pt(rr[j], cc[j])))
    return out


def quality(name, router, ends, k=3):
    rows = []
    for m in METHODS:
        found, stretch, share, lopt, iters, cands, secs, budget = [], [], [], [], [], [], [], []
        searches = []
        for a, b in ends:
            t = time.perf_counter()
            alts = alternatives(router, a, b, k=k, method=m)
            secs.append(time.perf_counter() - t)
            found.append(alts.count)
            for alt in alts.routes[1:]:
                stretch.append(alt.stretch)
                share.append(alt.sharing)
                lopt.append(alt.local_opt >= 1 - 1e-9)
            if m.startswith("penalty"):
                # a fixed budget of 12 searches: the search that found the last kept route
                full = alternatives(router, a, b, k=k, method=m, max_iterations=12, patience=12)
                iters.append(max(x.iteration for x in full.routes))
                budget.append(full.count)
            cands.append(alts.candidates)
            searches.append(alts.searches / max(alts.count - 1, 1))
        rows.append(dict(plan=name, method=m, pairs=len(ends), distinct=float(np.mean(found)),
                         stretch=float(np.mean(stretch)) if stretch else float("nan"),
                         sharing=float(np.mean(share)) if share else float("nan"),
                         t_ok=float(np.mean(lopt)) if lopt else float("nan"),
                         iterations=float(np.mean(iters)) if iters else float("nan"),
                         found12=float(np.mean(budget)) if budget else float("nan"),
                         candidates=float(np.mean(cands)), searches=float(np.mean(searches)),
                         ms=1000 * float(np.median(secs))))
    return rows


def print_rows(rows):
    print(f"{'plan':<16} {'method':<17} {'pairs':>5} {'distinct':>8} {'stretch':>7} {'sharing':>7} "
          f"{'T-ok':>5} {'iters':>6} {'in 12':>6} {'cands':>7} {'srch/alt':>8} {'ms':>8}")
    for r in rows:
        print(f"{r['plan']:<16} {r['method']:<17} {r['pairs']:>5} {r['distinct']:>8.2f} "
              f"{r['stretch']:>7.3f} {r['sharing']:>7.3f} {r['t_ok']:>5.2f} {r['iterations']:>6.2f} "
              f"{r['found12']:>6.2f} "
              f"{r['candidates']:>7.1f} {r['searches']:>8.2f} {r['ms']:>8.1f}")


def block_grid(size, cell=250, corridor=40, door=14, wall=4):
    """A square plan of solid blocks with corridors between them and a door at every corridor end.

    Every corridor segment between two crossings is its own room, so there
    are many routes that are distinct by room sets (a grid of loops).
    """
    free = np.zeros((size, size), bool)
    lines = list(range(wall, size - corridor - wall, cell))
    for a in lines:
        free[a:a + corridor, wall:size - wall] = True
        free[wall:size - wall, a:a + corridor] = True
    # narrow every corridor next to each crossing: walls with a door of width `door`
    lo, hi = (corridor - door) // 2, (corridor - door) // 2 + door
    for a in lines:
        for b in lines:
            for off in (-2 * wall, corridor + wall):
                r0 = b + off
                if 0 <= r0 and r0 + wall <= size:  # wall across the vertical corridor at column a
                    free[r0:r0 + wall, a:a + corridor] = False
                    free[r0:r0 + wall, a + lo:a + hi] = True
                    free[a:a + corridor, r0:r0 + wall] = False
                    free[a + lo:a + hi, r0:r0 + wall] = True
    return free


def best(fn, repeat=3):
    """Least wall time of ``repeat`` calls (the machine is shared) and the last result."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def speed(size, n_pairs, rng):
    plan = io.floorplan_from_array(block_grid(size))
    t = time.perf_counter()
    router = Router(plan.free)
    router.rooms  # noqa: B018
    prep = time.perf_counter() - t
    ends = pairs(router, n_pairs, rng, min_dist=0.4)
    out = []
    for m in METHODS:
        alternatives(router, *ends[0], k=3, method=m)  # warm-up: labels, work arrays
        ratios, counts, work = [], [], []
        for a, b in ends:
            t1, route = best(lambda: router.route(a, b))
            t2, alts = best(lambda: alternatives(router, a, b, k=3, method=m))
            ratios.append(t2 / t1)
            counts.append(alts.count)
            work.append(alts.settled / route.settled)
        ratios, counts, work = np.array(ratios), np.array(counts), np.array(work)
        ok = counts >= 3
        out.append(dict(method=m, median_ratio=float(np.median(ratios)), found=float(np.mean(counts)),
                        k3=float(np.mean(ok)), median_settled=float(np.median(work)),
                        median_ratio_k3=float(np.median(ratios[ok])) if ok.any() else float("nan")))
    return prep, out


def corridor_plans():
    """Routes found and searches per method on the known corridor plans (K = 3, defaults)."""
    hall = np.zeros((42, 82), bool)
    hall[1:-1, 1:-1] = True
    for r in range(8, 36, 9):
        for c in range(10, 75, 10):
            hall[r:r + 2, c:c + 2] = False
    n, block, corridor = 3, 6, 3  # the 3 x 3 block grid of the tests: 2 classes within 1.25
    side = n * block + (n + 1) * corridor
    grid = np.zeros((side + 2, side + 2), bool)
    grid[1:-1, 1:-1] = True
    for i in range(n):
        for j in range(n):
            r0, c0 = 1 + corridor + i * (block + corridor), 1 + corridor + j * (block + corridor)
            grid[r0:r0 + block, c0:c0 + block] = False
    cases = [("two open corridors", synthetic.corridor_loop(n_corridors=2).free, 2),
             ("two corridors, doors", synthetic.corridor_loop(n_corridors=2, door=2).free, 2),
             ("one open corridor", synthetic.corridor_loop(n_corridors=1).free, 1),
             ("one corridor, doors", synthetic.corridor_loop(n_corridors=1, door=2).free, 1)]
    print("Corridor plans (K = 3, default distinct rooms+homotopy): routes found / expected, "
          "shortest-path searches (per route found)")
    print(f"{'plan':<22} " + " ".join(f"{m:>21}" for m in METHODS))
    ends = ((12.5, 17.5), (75.5, 17.5))
    mid = 16.5
    for name, free, want in cases + [("pillared hall", hall, 1), ("3x3 block grid", grid, 2)]:
        router = Router(free)
        pts = {"pillared hall": ((3.5, 20.5), (78.5, 20.5)),
               "3x3 block grid": ((2.5, mid), (side - 2.5, mid))}.get(name, ends)
        cells = []
        for m in METHODS:
            a = alternatives(router, *pts, k=3, method=m)
            cells.append(f"{a.count}/{want}, {a.searches} srch ({a.searches / a.count:.1f})")
        print(f"{name:<22} " + " ".join(f"{c:>21}" for c in cells))
    print()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pairs", type=int, default=10)
    ap.add_argument("--size", type=int, default=2000)
    ap.add_argument("--skip-ipa", action="store_true")
    ap.add_argument("--skip-speed", action="store_true")
    ap.add_argument("--skip-quality", action="store_true")
    ap.add_argument("--json")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    res = {"quality": []}
    if args.skip_quality:
        plans = []
    else:
        corridor_plans()
        plans = [("corridor_loop", synthetic.corridor_loop(n_corridors=2, room=(60, 40), corridor=12,
                                                           length=80, door=4).free),
                 ("office_600x800", synthetic.office_floor((600, 800), seed=1).free)]
    if args.skip_quality:
        pass
    elif not args.skip_ipa and IPA.is_dir():
        for p in sorted(IPA.glob("*.png")):
            if p.stem.endswith(("_furnitures", "_gt_segmentation")):
                continue
            plans.append((p.stem[:16], io.read_floorplan(p).free))
    elif not args.skip_ipa:
        print(f"ipa maps: skipped ({IPA} is absent)")
    for name, free in plans:
        router = Router(free)
        router.rooms  # noqa: B018
        if name == "corridor_loop":
            rows, cols = free.shape
            ends = [((10.5, rows / 2), (cols - 10.5, rows / 2))] + pairs(router, args.pairs - 1, rng, 0.5)
        else:
            ends = pairs(router, args.pairs, rng)
        if not ends:
            continue
        rows = quality(name, router, ends)
        res["quality"].extend(rows)
    print("Quality (K = 3, distinct by rooms+homotopy; stretch (cost ratio)/sharing/T-ok over the "
          "alternatives beyond the optimal route; srch/alt: searches per alternative found):")
    print_rows(res["quality"])
    # totals per method
    print("\nMean over all plans:")
    tot = []
    for m in METHODS:
        rr = [r for r in res["quality"] if r["method"] == m]
        w = np.array([r["pairs"] for r in rr], float)
        def avg(key):
            v = np.array([r[key] for r in rr], float)
            ok = ~np.isnan(v)
            return float((v[ok] * w[ok]).sum() / w[ok].sum()) if ok.any() else float("nan")
        tot.append(dict(plan="all", method=m, pairs=int(w.sum()), **{key: avg(key) for key in
                   ("distinct", "stretch", "sharing", "t_ok", "iterations", "found12", "candidates",
                    "searches", "ms")}))
    print_rows(tot)
    res["totals"] = tot
    if not args.skip_speed:
        prep, sp = speed(args.size, args.pairs, rng)
        print(f"\nSpeed on a {args.size} x {args.size} block grid (router + rooms prepared in {prep:.1f} s); "
              "alternatives query (K = 3) / one shortest-path query, median over pairs (target <= 4):")
        for r in sp:
            print(f"  {r['method']:<17} {r['median_ratio']:6.2f}x (pairs reaching K=3: "
                  f"{r['median_ratio_k3']:.2f}x), pixels settled {r['median_settled']:.2f}x; routes "
                  f"found {r['found']:.2f}, K=3 reached in {100 * r['k3']:.0f}% of pairs")
        res["speed"] = sp
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
