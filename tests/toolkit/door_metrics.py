"""How well computed doors match the true doors of a synthetic plan (tests and benchmarks/doors.py).

Plain numpy, written apart from the code it checks: the true door lines come
from :attr:`indoortopo.synthetic.SyntheticPlan.door_lines`, and a true door
is matched to the computed door between the computed rooms on its two sides.
"""

import numpy as np


def segment_distance(points, a, b):
    """Distance of each (row, col) point (k, 2) to the segment a-b."""
    d = b - a
    t = np.clip(((points - a) @ d) / max(d @ d, 1e-12), 0.0, 1.0)
    return np.hypot(*(points - (a + t[:, None] * d)).T)


def border_points(labels, ra, rb, centre, radius):
    """Points of the border between rooms ``ra`` and ``rb`` within ``radius`` of ``centre``.

    The midpoint of every pixel edge between a pixel of one and a 4-neighbour
    of the other, and the shared corner of pixels of the two that touch only
    diagonally.
    """
    pts = []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = labels[: labels.shape[0] - dr, max(0, -dc): labels.shape[1] - max(0, dc)]
        b = labels[dr:, max(0, dc): labels.shape[1] + min(0, dc)]
        hit = ((a == ra) & (b == rb)) | ((a == rb) & (b == ra))
        if dr and dc:  # diagonal: only where the two 4-paths between them are of neither room
            side1 = labels[: labels.shape[0] - 1, max(0, dc): labels.shape[1] + min(0, dc)]
            side2 = labels[1:, max(0, -dc): labels.shape[1] - max(0, dc)]
            hit &= ~np.isin(side1, (ra, rb)) & ~np.isin(side2, (ra, rb))
        r, c = np.nonzero(hit)
        c = c + max(0, -dc)
        if dr and dc:
            pts.append(np.stack([r + 1.0, c + (1.0 if dc > 0 else 0.0)], axis=1))
        else:
            pts.append(np.stack([r + 0.5 + 0.5 * dr, c + 0.5 + 0.5 * dc], axis=1))
    pts = np.concatenate(pts)
    return pts[np.hypot(*(pts - centre).T) <= radius]


def hausdorff_to_segment(points, a, b, step=0.25):
    """Hausdorff distance between a finite point set and the segment a-b (inf if no points)."""
    if len(points) == 0:
        return np.inf
    n = max(2, int(np.ceil(np.hypot(*(b - a)) / step)) + 1)
    samples = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    near = np.sqrt(((samples[:, None, :] - points[None, :, :]) ** 2).sum(-1)).min(axis=1)
    return max(float(segment_distance(points, a, b).max()), float(near.max()))


def side_rooms(labels, plan):
    """Computed room on either side of every true door (d, 2), 0 where blocked.

    Sampled on the normal through the true line's midpoint, half the wall and
    half the door's width beyond each face of the wall.
    """
    out = np.zeros((len(plan.doors), 2), dtype=np.int64)
    for i, (rect, line) in enumerate(zip(plan.doors, plan.door_lines)):
        v = line[1] - line[0]
        width = np.hypot(*v)
        normal = np.array([-v[1], v[0]]) / width
        thick = abs(normal[0]) * (rect[2] - rect[0] + 1) + abs(normal[1]) * (rect[3] - rect[1] + 1)
        for j, sign in enumerate((-1.0, 1.0)):
            r, c = np.floor(line.mean(axis=0) + sign * (thick + width) / 2 * normal).astype(int)
            out[i, j] = labels[r, c]
    return out


def match_doors(rooms, plan):
    """Index of the computed door of every true door (-1 when none joins the rooms on its two sides nearby)."""
    sides = side_rooms(rooms.labels, plan)
    d = rooms.doors
    mids = d.ends.mean(axis=1)
    out = np.full(len(plan.doors), -1, dtype=np.int64)
    for i, ((ra, rb), line) in enumerate(zip(sides, plan.door_lines)):
        cand = np.flatnonzero(((d.room_a == ra) & (d.room_b == rb)) | ((d.room_a == rb) & (d.room_b == ra)))
        if cand.size == 0:
            continue
        dist = np.hypot(*(mids[cand] - line.mean(axis=0)).T)
        if dist.min() < np.hypot(*(line[1] - line[0])):
            out[i] = cand[np.argmin(dist)]
    return out


def door_errors(rooms, plan):
    """Per true door: angle error (degrees), length error (pixels), border Hausdorff (pixels).

    Returns a dict of float arrays of shape (d,) and the matched door index;
    unmatched doors get inf errors.  The border is that between the matched
    door's two rooms within one door width of the true line's midpoint; its
    Hausdorff distance is to the computed door line.
    """
    match = match_doors(rooms, plan)
    d = rooms.doors
    n = len(match)
    angle, length, border = np.full(n, np.inf), np.full(n, np.inf), np.full(n, np.inf)
    for i, k in enumerate(match.tolist()):
        if k < 0:
            continue
        true = plan.door_lines[i]
        tv, cv = true[1] - true[0], d.ends[k, 1] - d.ends[k, 0]
        cos = abs(tv @ cv) / max(np.hypot(*tv) * np.hypot(*cv), 1e-12)
        angle[i] = np.degrees(np.arccos(min(1.0, cos)))
        length[i] = abs(np.hypot(*cv) - np.hypot(*tv))
        pts = border_points(rooms.labels, d.room_a[k], d.room_b[k], true.mean(axis=0), np.hypot(*tv))
        border[i] = hausdorff_to_segment(pts, d.ends[k, 0], d.ends[k, 1])
    return {"angle": angle, "length": length, "border": border, "match": match}
