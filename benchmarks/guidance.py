"""Guidance over many random routes on the ipa maps: instruction counts, lengths and rule checks.

For every unfurnished ipa map (../shared/data/rooms/ipa, skipped when absent), PAIRS random
start/goal pairs (free pixels of height >= 3 in one connected part, route at least 4 m), N = 3,
5 and 10: the number of instructions, their lengths (m), the share of steps that name a door
landmark, and the rule violations (an instruction under MIN_LENGTH in a multi-step text, a turn
without a direction, the same action twice without a turn or door, more than N steps, lengths
that do not add up to the route within 1 %); expected: none.

Usage: python benchmarks/guidance.py [--pairs 20] [--maps office_a office_e ...]
"""

import argparse
import re
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "toolkit"))

from indoortopo import io  # noqa: E402
from indoortopo.routing.guidance import MIN_LENGTH, guide  # noqa: E402
from indoortopo.routing import Router  # noqa: E402

IPA = ROOT.parent / "shared" / "data" / "rooms" / "ipa"
_TURN = re.compile(r"\bturn\b(?! (left|right))")


def violations(g, route_length, n):
    ins = g.instructions
    bad = []
    if len(ins) > n:
        bad.append("more than N")
    if abs(sum(x.length for x in ins) - route_length) > 0.01 * route_length:
        bad.append("lengths")
    for k, x in enumerate(ins):
        if x.length < MIN_LENGTH and len(ins) > 1:
            bad.append("short")
        if _TURN.search(x.text) or "continue past" in x.text:
            bad.append("turn without direction")
        if k and x.regions[0] == ins[k - 1].regions[1] and x.direction == "straight" \
                and ins[k - 1].doors == 0:
            bad.append("repeated action")
    return bad


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pairs", type=int, default=20)
    ap.add_argument("--maps", nargs="*")
    args = ap.parse_args()
    if not IPA.is_dir():
        print(f"skipped: {IPA} is absent")
        return
    maps = args.maps or sorted(p.stem for p in IPA.glob("*.png")
                               if not p.stem.endswith(("_furnitures", "_gt_segmentation")))
    stats = {n: dict(count=[], length=[], landmark=0, end=0, steps=0, bad={}) for n in (3, 5, 10)}
    t0 = time.perf_counter()
    routes = 0
    for name in maps:
        plan = io.read_floorplan(IPA / f"{name}.png", pixel_size=0.05)
        r = Router(plan)
        rng = np.random.default_rng(20)
        rr, cc = np.nonzero(r.pyramid.height >= 3)
        t = plan.transform
        done = tries = 0
        while done < args.pairs and tries < 20 * args.pairs:
            tries += 1
            i, j = rng.integers(rr.size, size=2)
            if r.parts[rr[i], cc[i]] != r.parts[rr[j], cc[j]]:
                continue
            a = (t.a * (cc[i] + 0.5) + t.c, t.e * (rr[i] + 0.5) + t.f)
            b = (t.a * (cc[j] + 0.5) + t.c, t.e * (rr[j] + 0.5) + t.f)
            route = r.route(a, b)
            if route.length < 4.0:
                continue
            done += 1
            for n, s in stats.items():
                g = guide(r, route, max_instructions=n, metres_per_pixel=0.05)
                s["count"].append(g.count)
                s["length"] += [x.length for x in g.instructions]
                s["steps"] += g.count
                s["landmark"] += sum(" door on your " in x.text for x in g.instructions)
                s["end"] += sum("to its end" in x.text for x in g.instructions)
                for v in violations(g, route.length, n):
                    s["bad"][v] = s["bad"].get(v, 0) + 1
        routes += done
    print(f"{routes} routes on {len(maps)} ipa maps ({time.perf_counter() - t0:.0f} s)")
    print(f"{'N':>3} {'steps mean':>10} {'min':>4} {'max':>4} {'len min':>8} {'len median':>10} "
          f"{'len max':>8} {'landmarks':>9} violations")
    for n, s in stats.items():
        c, ln = np.array(s["count"]), np.array(s["length"])
        print(f"{n:>3} {c.mean():>10.2f} {c.min():>4} {c.max():>4} {ln.min():>8.1f} "
              f"{np.median(ln):>10.1f} {ln.max():>8.1f} {s['landmark'] / max(s['steps'], 1):>9.1%} "
              f"{s['bad'] or 'none'}")
    print("routes by number of instructions: " + "; ".join(
        f"N = {n}: " + ", ".join(f"{k} steps {v}" for k, v in zip(*np.unique(s["count"], return_counts=True)))
        for n, s in stats.items()))
    print("steps naming 'to its end': " + ", ".join(
        f"N = {n}: {s['end'] / max(s['steps'], 1):.1%}" for n, s in stats.items()))


if __name__ == "__main__":
    main()
