"""Turn-by-turn guidance across floors (re-exported by :mod:`indoortopo.building`).

A :class:`~indoortopo.building.BuildingRoute` is a sequence of floor legs
joined by connector rides.  :func:`indoortopo.building.guide_building` describes every leg with
the single-floor guidance of :func:`indoortopo.routing.guidance.guide` and every
floor change with an instruction of its own ("Take the stairs S1 up to
level 1.").

Budget rule
-----------
``max_instructions = N`` is the budget for the *walking* steps; floor
changes are always told and come on top.  Every walking leg (a leg of
nonzero length) gets at least one step, and the remaining ``N - W`` steps go
one at a time to the leg with the most metres per step, as long as that leg
has finer descriptions left.  Consecutive floor changes on one connector
(riding an elevator from level 0 to level 2) are a single instruction.  So
the number of instructions is at most ``max(N, W) + R``, with ``W`` the
walking legs and ``R`` the rides; when ``N >= W`` (the usual case) that is
at most ``N`` plus the number of floor changes of the route.
"""

from dataclasses import dataclass, field

from ..routing.guidance import guide, Instruction

__all__ = ["BuildingInstruction", "BuildingGuidance", "guide_route"]


@dataclass(frozen=True)
class BuildingInstruction(Instruction):
    """One step of a building route's guidance: an :class:`~indoortopo.routing.guidance.Instruction`
    with its floor.

    Attributes
    ----------
    floor : str
        Floor id where the step starts (for a floor change: the floor left).
    floor_level : int
        Level number of ``floor``.
    leg : int
        0-based index into ``BuildingRoute.legs`` of a walking step, -1 for a
        floor change.
    connector, connector_kind : str
        The connector ridden (``""`` for walking steps).
    to_floor : str
        Floor id where the step ends (``floor`` for walking steps).
    to_level : int
        Level number of ``to_floor``.

    Notes
    -----
    A floor change has ``kind = "floor_change"``, ``length = 0`` (no
    horizontal walking; the ride's walking-equivalent metres are in
    ``BuildingRoute.transfers``), ``start = stop = -1``.  For walking steps
    ``start`` and ``stop`` index the vertices of ``legs[leg].route`` and
    ``level`` is the pyramid level of the cut (as in the single-floor
    guidance); ``dist_from`` and ``dist_to`` run along the whole building
    route.
    """

    floor: str = ""
    floor_level: int = 0
    leg: int = -1
    connector: str = ""
    connector_kind: str = ""
    to_floor: str = ""
    to_level: int = 0


@dataclass(frozen=True, eq=False)
class BuildingGuidance:
    """Guidance for a building route.

    Attributes
    ----------
    instructions : tuple of BuildingInstruction
    max_instructions : int
        The walking budget N (see the module docstring for the rule).
    unit : str
        ``"m"`` when every floor's metres are known, else ``"map units"``
        (or ``"px"``).
    length : float
        Walking length in ``unit``; the instructions' lengths add up to it.
    legs : tuple of (int, Guidance)
        Leg index and single-floor guidance of every walking leg.
    budgets : tuple of int
        Steps given to each walking leg (same order as ``legs``).
    rides : int
        Number of floor-change instructions.
    """

    instructions: tuple
    max_instructions: int
    unit: str
    length: float
    legs: tuple = field(repr=False)
    budgets: tuple
    rides: int

    @property
    def count(self):
        return len(self.instructions)

    @property
    def text(self):
        """Numbered lines, one per instruction, ending with a newline."""
        return "".join(f"{i.step}. {i.text}\n" for i in self.instructions)


_VERBS = {"stairs": "Take the stairs", "elevator": "Take the elevator", "ramp": "Take the ramp"}


def _retarget(text, target):
    """Point a leg's last sentence at the connector instead of the destination."""
    text = text.replace("the destination", target).replace("; you have arrived", "")
    return text


def guide_route(broute, router, max_instructions):
    """The instructions of :func:`indoortopo.building.guide_building`, its arguments checked.

    ``router`` is the :class:`~indoortopo.building.BuildingRouter` that found
    ``broute``; ``max_instructions`` an int >= 1.
    """
    b = router.building
    n_max = int(max_instructions)
    legs, transfers = broute.legs, broute.transfers
    mpps = [b.floor(lg.floor).plan.metres_per_pixel for lg in legs]
    metric = all(m is not None for m in mpps)

    # items in order: ("walk", leg index) and ("ride", connector, from_floor, to_floor)
    items = []
    for i, lg in enumerate(legs):
        if lg.route is not None:
            items.append(["walk", i])
        if i < len(transfers):
            t = transfers[i]
            last = items[-1] if items else None
            if last is not None and last[0] == "ride" and last[1] == t.connector and lg.route is None:
                last[3] = t.to_floor  # one ride through an intermediate floor
            else:
                items.append(["ride", t.connector, t.from_floor, t.to_floor])
    walks = [it[1] for it in items if it[0] == "walk"]

    # per walking leg: segments, and the finest count within the budget (the cap)
    def run(i, n, segs=None):
        lg = legs[i]
        r = router.router(lg.floor)
        return guide(r, lg.route, max_instructions=n, segments=segs,
                     metres_per_pixel=mpps[i] if metric else None)

    segs = {i: router.router(legs[i].floor).segments(legs[i].route) for i in walks}
    caps = {i: run(i, n_max, segs[i]).count for i in walks}
    budget = {i: 1 for i in walks}
    extra = n_max - len(walks)
    while extra > 0:
        open_ = [i for i in walks if budget[i] < caps[i]]
        if not open_:
            break
        best = max(open_, key=lambda i: (legs[i].length / budget[i], -i))
        budget[best] += 1
        extra -= 1
    guides = {i: run(i, budget[i], segs[i]) for i in walks}

    unit = guides[walks[0]].unit if walks else ("m" if metric else "map units")
    out = []
    offset = 0.0

    def add(**kw):
        out.append(BuildingInstruction(step=len(out) + 1, **kw))

    for k, it in enumerate(items):
        final = k == len(items) - 1
        if it[0] == "walk":
            i = it[1]
            g = guides[i]
            fl = b.floor(legs[i].floor)
            target = None
            if not final:
                nxt = items[k + 1]
                target = f"the {b.connector(nxt[1]).kind} {nxt[1]}"
            for j, ins in enumerate(g.instructions):
                text = ins.text
                if target is not None and j == len(g.instructions) - 1:
                    text = _retarget(text, target)
                add(kind=ins.kind, direction=ins.direction, angle=ins.angle,
                    length=ins.length, dist_from=offset + ins.dist_from, dist_to=offset + ins.dist_to,
                    start=ins.start, stop=ins.stop, doors=ins.doors, turns=ins.turns, level=ins.level,
                    text=text, floor=fl.id, floor_level=int(fl.level), leg=int(i), to_floor=fl.id,
                    to_level=int(fl.level))
            offset += g.length
        else:
            _, cid, fa_id, fb_id = it
            c = b.connector(cid)
            fa, fb = b.floor(fa_id), b.floor(fb_id)
            way = "up" if (fb.level, fb.elevation) > (fa.level, fa.elevation) else "down"
            text = f"{_VERBS[c.kind]} {cid} {way} to level {fb.level}"
            text += "; you have arrived." if final else "."
            add(kind="floor_change", direction="", angle=0.0, length=0.0, dist_from=offset,
                dist_to=offset, start=-1, stop=-1, doors=0, turns=0, level=-1, text=text,
                floor=fa.id, floor_level=int(fa.level), leg=-1, connector=cid, connector_kind=c.kind,
                to_floor=fb.id, to_level=int(fb.level))
    if not out:  # start and goal on one pixel
        fl = b.floor(broute.start[2])
        add(kind="go", direction="", angle=0.0, length=0.0, dist_from=0.0, dist_to=0.0, start=0,
            stop=0, doors=0, turns=0, level=-1, text="You are at the destination.", floor=fl.id,
            floor_level=int(fl.level), leg=0, to_floor=fl.id, to_level=int(fl.level))
    rides = sum(it[0] == "ride" for it in items)
    return BuildingGuidance(instructions=tuple(out), max_instructions=n_max, unit=unit,
                            length=float(offset), legs=tuple((i, guides[i]) for i in walks),
                            budgets=tuple(budget[i] for i in walks), rides=int(rides))

