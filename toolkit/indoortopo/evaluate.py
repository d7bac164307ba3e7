"""Scoring a room segmentation against a ground truth.

The scores are those of the room-segmentation survey of Bormann et al.
(2016): per-room *recall* and per-segment *precision* from the largest
overlaps, plus a one-to-one matching by intersection over union (IoU) that
gives a mean IoU and an F1 score, and counts of over- and under-segmented
rooms.  Labels are integer rasters in (row, col) order with 0 = not a room.

Ground truths come as images: the IPA data set draws room borders as dark
lines into the plan (:func:`truth_from_lines`), other sets paint every room
in its own colour (:func:`truth_from_colours`), and label rasters are read
as they are; :func:`read_truth` reads any of them from a file.
"""

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage

from .errors import ArgumentError, FormatError, InputFileError

__all__ = [
    "SegmentationScores",
    "evaluate",
    "truth_from_lines",
    "truth_from_colours",
    "read_truth",
    "GOOD_IOU",
    "COVER_FRACTION",
    "LINES_THRESHOLD",
]

#: IoU from which a matched room/segment pair counts as a correct detection.
GOOD_IOU = 0.5

#: Share of a room (resp. segment) another region must cover to count in
#: :attr:`SegmentationScores.over_segmented` (resp. ``under_segmented``).
COVER_FRACTION = 0.1

#: Grey values above this are room interior in an IPA line ground truth.
LINES_THRESHOLD = 250



def _dense(key_range, n_pixels):
    """True if keys in [0, key_range) are best counted with np.bincount (else np.unique)."""
    return key_range <= 4 * n_pixels + 65536

_PER_ROOM_DTYPE = np.dtype(
    [
        ("room", np.int64),
        ("size", np.int64),
        ("recall", np.float64),
        ("best_iou", np.float64),
        ("segment", np.int64),
        ("iou", np.float64),
    ]
)


@dataclass(frozen=True, eq=False)
class SegmentationScores:
    """Scores of a room segmentation against a ground truth.

    Every score is in [0, 1]; 1 is perfect.  Only regions of more than
    ``min_size`` pixels take part (see :func:`evaluate`).

    Attributes
    ----------
    recall : float
        Mean over ground-truth rooms of the largest overlap of the room with
        any segment divided by the room's size [1]_.
    precision : float
        Mean over segments of the largest overlap of the segment with any
        ground-truth room divided by the segment's size [1]_.
    recall_pixel : float
        Pixel-weighted recall: sum over rooms of the largest overlap divided
        by the total number of room pixels.
    precision_pixel : float
        Pixel-weighted precision: sum over segments of the largest overlap
        divided by the total number of segment pixels.
    mean_iou : float
        Mean over ground-truth rooms of the IoU with the segment matched to
        the room (0 for an unmatched room).
    f1 : float
        ``2 n_matched / (n_rooms + n_segments)``: harmonic mean of the share
        of rooms and the share of segments in a good match.
    n_rooms : int
        Ground-truth rooms (of more than ``min_size`` pixels).
    n_segments : int
        Segments (of more than ``min_size`` pixels).
    n_matched : int
        Matched pairs with IoU >= :data:`GOOD_IOU` (0.5).
    over_segmented : int
        Rooms without a good match that at least two segments each cover
        for at least :data:`COVER_FRACTION` (10 %) of the room's pixels.
    under_segmented : int
        Segments without a good match of which at least two rooms each make
        up at least :data:`COVER_FRACTION` (10 %) of the segment's pixels.
    per_room : numpy.ndarray, structured, shape (n_rooms,)
        One record per ground-truth room, in increasing label order, with
        fields ``room`` (label in the truth), ``size`` (pixels), ``recall``
        (largest overlap / size), ``best_iou`` (largest IoU with any
        segment), ``segment`` (label of the matched segment in the
        prediction, 0 if none) and ``iou`` (IoU with the matched segment, 0
        if none).

    Notes
    -----
    Instances compare by identity (``eq=False``) as they hold an array.
    """

    recall: float
    precision: float
    recall_pixel: float
    precision_pixel: float
    mean_iou: float
    f1: float
    n_rooms: int
    n_segments: int
    n_matched: int
    over_segmented: int
    under_segmented: int
    per_room: np.ndarray

    def as_dict(self):
        """The scalar scores as a dict of plain ``float`` and ``int`` (for JSON or tables).

        ``per_room`` is left out.

        Returns
        -------
        dict
        """
        keys = (
            "recall", "precision", "recall_pixel", "precision_pixel", "mean_iou", "f1",
            "n_rooms", "n_segments", "n_matched", "over_segmented", "under_segmented",
        )
        out = {}
        for key in keys:
            value = getattr(self, key)
            out[key] = int(value) if key.startswith(("n_", "over", "under")) else float(value)
        return out


# ---------------------------------------------------------------------------
# Argument checks
# ---------------------------------------------------------------------------


def _label_array(labels, name):
    if hasattr(labels, "labels") and not isinstance(labels, np.ndarray):
        labels = labels.labels  # a Rooms result
    arr = np.asarray(labels)
    if arr.ndim != 2:
        raise ArgumentError(f"{name} must be a 2-D (rows, cols) label array, got shape {arr.shape}")
    if arr.dtype == np.bool_:
        return arr.astype(np.int64)
    if not np.issubdtype(arr.dtype, np.integer):
        raise ArgumentError(
            f"{name} must hold integer room labels (0 = not a room), got dtype {arr.dtype}; "
            "build labels with truth_from_lines, truth_from_colours or read_truth"
        )
    if arr.size and np.issubdtype(arr.dtype, np.signedinteger) and arr.min() < 0:
        raise ArgumentError(f"{name} has negative labels (min {arr.min()}); use 0 for 'not a room'")
    return arr


def _min_size(min_size):
    if isinstance(min_size, (bool, np.bool_)) or not isinstance(min_size, (int, np.integer)):
        raise ArgumentError(f"min_size must be an integer number of pixels >= 0, got {min_size!r}")
    if min_size < 0:
        raise ArgumentError(f"min_size must be >= 0, got {min_size}")
    return int(min_size)


def _compact(labels, min_size):
    """Renumber the regions of more than ``min_size`` pixels 1..n.

    Returns (flat compact labels, int64; original label of each id 1..n;
    size of each id 1..n).
    """
    flat = labels.ravel()
    top = int(flat.max()) if flat.size else 0
    if _dense(top + 1, flat.size):
        counts = np.bincount(flat.astype(np.intp, copy=False), minlength=1)
        counts[0] = 0
        keep = np.flatnonzero(counts > min_size)
        lut = np.zeros(counts.size, dtype=np.int64)
        lut[keep] = np.arange(1, keep.size + 1)
        return lut[flat], keep.astype(np.int64), counts[keep].astype(np.int64)
    values, inverse, counts = np.unique(flat, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    keep_mask = (counts > min_size) & (values != 0)
    ids = np.zeros(values.size, dtype=np.int64)
    ids[keep_mask] = np.arange(1, int(keep_mask.sum()) + 1)
    return ids[inverse], values[keep_mask].astype(np.int64), counts[keep_mask].astype(np.int64)


def _overlaps(pred, gt, n_pred, n_gt):
    """Sparse overlap table: (segment id, room id, pixels) for every touching pair."""
    both = (pred > 0) & (gt > 0)
    p, g = pred[both], gt[both]
    span = n_gt + 1
    if _dense((n_pred + 1) * span, p.size):
        counts = np.bincount(p * span + g, minlength=(n_pred + 1) * span)
        keys = np.flatnonzero(counts)
        counts = counts[keys]
    else:
        keys, counts = np.unique(p * span + g, return_counts=True)
    return keys // span, keys % span, counts.astype(np.int64)


def _greedy_match(seg, room, iou, overlap):
    """One-to-one matching, highest IoU first; returns the chosen pair indices."""
    # Ties: larger overlap first, then smaller room id, then smaller segment id.
    order = np.lexsort((seg, room, -overlap, -iou))
    used_seg, used_room, chosen = set(), set(), []
    for k in order:
        s, r = int(seg[k]), int(room[k])
        if s in used_seg or r in used_room:
            continue
        used_seg.add(s)
        used_room.add(r)
        chosen.append(k)
    return np.asarray(chosen, dtype=np.intp)


def _max_by(index, values, n):
    out = np.zeros(n + 1, dtype=values.dtype)
    np.maximum.at(out, index, values)
    return out[1:]


def _covered_twice(owner, other_size_ok, n):
    """Count of owners 1..n that have >= 2 entries where other_size_ok holds."""
    hits = np.bincount(owner[other_size_ok], minlength=n + 1)[1:]
    return hits >= 2


def evaluate(predicted, truth, *, min_size=100):
    """Score a room segmentation against a ground truth.

    Parameters
    ----------
    predicted : array_like of int, shape (rows, cols), or Rooms
        Segment label of every pixel, 0 = not a room (a
        :class:`~indoortopo.topology.rooms.Rooms` result gives its ``labels``).
    truth : array_like of int, shape (rows, cols)
        Ground-truth room label of every pixel, 0 = not a room.
    min_size : int, default 100
        Regions (all pixels of one label, connected or not) of at most
        ``min_size`` pixels are ignored on both sides, as if labelled 0.

    Returns
    -------
    SegmentationScores

    Raises
    ------
    ArgumentError
        Shapes differ, labels are not non-negative integers, ``min_size``
        is invalid, or the truth has no room of more than ``min_size``
        pixels.

    Notes
    -----
    Let rooms :math:`G_j` (ground truth) and segments :math:`P_i` be the
    pixel sets of the labels left after the ``min_size`` filter, with
    overlaps :math:`o_{ij} = |P_i \\cap G_j|`.  Pixels labelled 0 on one side
    still count in the size of the region on the other side: a segment
    spilling into a wall or outside the ground truth loses precision.
    Following Bormann et al. [1]_:

    * recall :math:`= \\frac{1}{n_G} \\sum_j \\max_i o_{ij} / |G_j|`,
    * precision :math:`= \\frac{1}{n_P} \\sum_i \\max_j o_{ij} / |P_i|`
      (0 if there is no segment),
    * pixel-weighted recall :math:`= \\sum_j \\max_i o_{ij} / \\sum_j |G_j|`
      and pixel-weighted precision
      :math:`= \\sum_i \\max_j o_{ij} / \\sum_i |P_i|`.

    Matching: with :math:`\\mathrm{IoU}_{ij} = o_{ij} / (|P_i| + |G_j| -
    o_{ij})`, pairs with :math:`o_{ij} > 0` are taken in decreasing IoU
    (ties: larger overlap, then smaller room, then smaller segment id) and
    kept when neither the room nor the segment is already matched.  The
    mean IoU is the sum of the matched IoUs divided by :math:`n_G`
    (unmatched rooms score 0).  A match with IoU >= 0.5 is a correct
    detection; with :math:`m` of them, F1 :math:`= 2m / (n_G + n_P)`.  (A
    pair with IoU > 0.5 is the best match of both its members, so these
    matches do not depend on the greedy order.)

    A room is *over-segmented* when its match has IoU < 0.5 (or it has
    none) and at least two segments each cover at least 10 % of its pixels;
    a segment is *under-segmented* when, symmetrically, its match has IoU <
    0.5 and at least two rooms each make up at least 10 % of it.  Swapping
    the arguments swaps the two counts.

    The overlap table is built from the pairs of labels present (a
    ``bincount`` or ``unique`` of combined keys), so the cost is a few
    passes over the pixels whatever the number of labels.

    References
    ----------
    .. [1] R. Bormann, F. Jordan, W. Li, J. Hampp and M. Hägele, "Room
       segmentation: Survey, implementation, and analysis", IEEE
       International Conference on Robotics and Automation (ICRA), 2016,
       pp. 1019-1026. :doi:`10.1109/ICRA.2016.7487234`

    Examples
    --------
    One 10 x 20 room split into two halves:

    >>> import numpy as np
    >>> truth = np.ones((10, 20), dtype=int)
    >>> halves = np.ones((10, 20), dtype=int)
    >>> halves[:, 10:] = 2
    >>> s = evaluate(halves, truth, min_size=10)
    >>> s.recall, s.precision, s.mean_iou, s.f1, s.n_segments
    (0.5, 1.0, 0.5, 0.6666666666666666, 2)
    """
    pred = _label_array(predicted, "predicted")
    gt = _label_array(truth, "truth")
    if pred.shape != gt.shape:
        raise ArgumentError(
            f"predicted has shape {pred.shape} but truth has shape {gt.shape}; "
            "both must be label rasters of the same (rows, cols) grid"
        )
    min_size = _min_size(min_size)
    p, p_label, p_size = _compact(pred, min_size)
    g, g_label, g_size = _compact(gt, min_size)
    n_p, n_g = int(p_size.size), int(g_size.size)
    if n_g == 0:
        raise ArgumentError(
            f"truth has no room of more than min_size={min_size} pixels, so there is nothing to "
            "score against; check the ground truth (0 = not a room) or lower min_size"
        )
    seg, room, ov = _overlaps(p, g, n_p, n_g)
    del p, g
    iou = ov / (p_size[seg - 1] + g_size[room - 1] - ov)

    best_ov_room = _max_by(room, ov, n_g)
    best_ov_seg = _max_by(seg, ov, n_p)
    recall = float(np.mean(best_ov_room / g_size))
    precision = float(np.mean(best_ov_seg / p_size)) if n_p else 0.0
    recall_pixel = float(best_ov_room.sum() / g_size.sum())
    precision_pixel = float(best_ov_seg.sum() / p_size.sum()) if n_p else 0.0

    chosen = _greedy_match(seg, room, iou, ov)
    match_seg = np.zeros(n_g + 1, dtype=np.int64)  # compact segment id matched to each room
    match_iou = np.zeros(n_g + 1)
    match_seg[room[chosen]] = seg[chosen]
    match_iou[room[chosen]] = iou[chosen]
    seg_iou = np.zeros(n_p + 1)
    seg_iou[seg[chosen]] = iou[chosen]
    good = iou[chosen] >= GOOD_IOU
    n_matched = int(np.count_nonzero(good))
    mean_iou = float(match_iou[1:].sum() / n_g)
    f1 = 2.0 * n_matched / (n_g + n_p)

    over = _covered_twice(room, ov >= COVER_FRACTION * g_size[room - 1], n_g)
    over &= match_iou[1:] < GOOD_IOU
    under = _covered_twice(seg, ov >= COVER_FRACTION * p_size[seg - 1], n_p)
    under &= seg_iou[1:] < GOOD_IOU

    per_room = np.zeros(n_g, dtype=_PER_ROOM_DTYPE)
    per_room["room"] = g_label
    per_room["size"] = g_size
    per_room["recall"] = best_ov_room / g_size
    per_room["best_iou"] = _max_by(room, iou, n_g)
    matched = match_seg[1:] > 0
    per_room["segment"][matched] = p_label[match_seg[1:][matched] - 1]
    per_room["iou"] = match_iou[1:]

    return SegmentationScores(
        recall=recall,
        precision=precision,
        recall_pixel=recall_pixel,
        precision_pixel=precision_pixel,
        mean_iou=mean_iou,
        f1=f1,
        n_rooms=n_g,
        n_segments=n_p,
        n_matched=n_matched,
        over_segmented=int(np.count_nonzero(over)),
        under_segmented=int(np.count_nonzero(under)),
        per_room=per_room,
    )


# ---------------------------------------------------------------------------
# Ground truths from images
# ---------------------------------------------------------------------------


def _luma_uint(channels):
    """ITU-R 601 luma of integer R, G, B rounded to the nearest integer (as indoortopo.io)."""
    r, g, b = (np.asarray(c, dtype=np.int64) for c in channels[:3])
    return (r * 299 + g * 587 + b * 114 + 500) // 1000


def truth_from_lines(image_grey, *, threshold=LINES_THRESHOLD):
    """Ground-truth rooms from an IPA-style image with room borders drawn in.

    Parameters
    ----------
    image_grey : array_like, shape (rows, cols) or (rows, cols, 3 or 4)
        Grey image (or RGB/RGBA, channels last, turned into ITU-R 601 luma;
        alpha 0 is not a room) where rooms are white and walls, doors' border
        lines and the outside are darker.
    threshold : float, default 250
        Pixels with grey ``> threshold`` are room interior (8-bit scale).

    Returns
    -------
    numpy.ndarray of int32, shape (rows, cols)
        Rooms numbered 1..n in row-major order of their first pixel, 0
        elsewhere.

    Notes
    -----
    A room is an 8-connected component of the pixels brighter than
    ``threshold``, as the ground truth of the IPA room-segmentation data set
    [1]_ is read (``gt_segmentation`` images, threshold 250).  Tiny
    components (anti-aliasing, noise) are left in; :func:`evaluate` drops
    regions of at most ``min_size`` pixels.

    References
    ----------
    .. [1] R. Bormann, F. Jordan, W. Li, J. Hampp and M. Hägele, "Room
       segmentation: Survey, implementation, and analysis", ICRA 2016.
       :doi:`10.1109/ICRA.2016.7487234`

    Examples
    --------
    >>> import numpy as np
    >>> img = np.full((3, 7), 255, dtype=np.uint8)
    >>> img[:, 3] = 0  # a border line
    >>> truth_from_lines(img).tolist()
    [[1, 1, 1, 0, 2, 2, 2], [1, 1, 1, 0, 2, 2, 2], [1, 1, 1, 0, 2, 2, 2]]
    """
    img = np.asarray(image_grey)
    valid = None
    if img.ndim == 3 and img.shape[2] in (3, 4):
        if not np.issubdtype(img.dtype, np.integer):
            raise ArgumentError(f"image_grey in colour must be an integer image, got dtype {img.dtype}")
        channels = np.moveaxis(img, 2, 0)
        if img.shape[2] == 4:
            valid = channels[3] != 0
        img = _luma_uint(channels)
    elif img.ndim != 2:
        raise ArgumentError(
            f"image_grey must be (rows, cols) grey or (rows, cols, 3|4) colour, got shape {img.shape}"
        )
    if not (np.issubdtype(img.dtype, np.integer) or np.issubdtype(img.dtype, np.floating)):
        raise ArgumentError(f"image_grey must hold numbers, got dtype {img.dtype}")
    inside = img > threshold
    if valid is not None:
        inside &= valid
    labels, _ = ndimage.label(inside, structure=np.ones((3, 3), dtype=bool))
    return labels.astype(np.int32, copy=False)


def truth_from_colours(rgb, *, ignore=()):
    """Ground-truth rooms from an image that paints each room in its own colour.

    Parameters
    ----------
    rgb : array_like of int, shape (rows, cols, 3 or 4)
        Colour image, channels last (R, G, B[, A]).
    ignore : sequence of (r, g, b), optional
        Further colours that are not a room (e.g. the grey of walls).

    Returns
    -------
    numpy.ndarray of int32, shape (rows, cols)
        One label per distinct colour, 1..n in row-major order of the
        colour's first pixel; 0 where there is no room.

    Notes
    -----
    Not a room: black (R = G = B = 0), white and near-white background
    (R, G and B all > 250, the threshold of :func:`truth_from_lines`),
    transparent pixels (alpha 0), and the ``ignore`` colours.  Pixels of
    one colour form one room even when they are not connected.
    Anti-aliased borders give small regions of blended colours; leave them
    to the ``min_size`` filter of :func:`evaluate`.

    Examples
    --------
    >>> import numpy as np
    >>> img = np.zeros((2, 4, 3), dtype=np.uint8)
    >>> img[:, :2] = (200, 30, 30)
    >>> img[:, 3] = 255
    >>> truth_from_colours(img).tolist()
    [[1, 1, 0, 0], [1, 1, 0, 0]]
    """
    img = np.asarray(rgb)
    if img.ndim != 3 or img.shape[2] not in (3, 4):
        raise ArgumentError(
            f"rgb must be a (rows, cols, 3|4) colour image (channels last), got shape {img.shape}; "
            "for a grey image with border lines use truth_from_lines"
        )
    if not np.issubdtype(img.dtype, np.integer):
        raise ArgumentError(f"rgb must be an integer (8-bit) image, got dtype {img.dtype}")
    if img.size and (img.min() < 0 or img.max() > 255):
        raise ArgumentError("rgb must hold 8-bit values 0..255; scale 16-bit images down first")
    rows, cols = img.shape[:2]
    r, g, b = (img[..., k].astype(np.int64) for k in range(3))
    key = (r << 16) | (g << 8) | b
    room = (key != 0) & ~((r > LINES_THRESHOLD) & (g > LINES_THRESHOLD) & (b > LINES_THRESHOLD))
    if img.shape[2] == 4:
        room &= img[..., 3] != 0
    for colour in ignore:
        try:
            cr, cg, cb = (int(v) for v in colour)
        except (TypeError, ValueError):
            raise ArgumentError(f"ignore must hold (r, g, b) triples, got {colour!r}") from None
        room &= key != ((cr << 16) | (cg << 8) | cb)
    labels = np.zeros((rows, cols), dtype=np.int32)
    keys = key[room]
    if keys.size:
        _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
        rank = np.empty(first.size, dtype=np.int32)
        rank[np.argsort(first, kind="stable")] = np.arange(1, first.size + 1, dtype=np.int32)
        labels[room] = rank[inverse.ravel()]
    return labels


_FORMATS = ("lines", "labels", "colour", "color")


def read_truth(path, *, fmt="lines"):
    """Read a ground-truth segmentation from a raster file.

    Parameters
    ----------
    path : str or os.PathLike
        Any raster GDAL reads (PNG, GeoTIFF, ...).
    fmt : {"lines", "labels", "colour"}
        ``"lines"``: rooms white, borders drawn dark (IPA data set), see
        :func:`truth_from_lines`; the image may be grey, grey + alpha, a
        palette, RGB or RGBA.  ``"labels"``: a one-band integer raster of
        room labels, 0 (and nodata) = not a room.  ``"colour"`` (or
        ``"color"``): one colour per room, see :func:`truth_from_colours`;
        RGB, RGBA or a palette image.

    Returns
    -------
    numpy.ndarray of int, shape (rows, cols)
        Room labels, 0 = not a room.

    Raises
    ------
    InputFileError
        The file does not exist.
    FormatError
        Unreadable file, or bands that do not fit ``fmt``.
    ArgumentError
        Unknown ``fmt``.

    Notes
    -----
    The file is read with rasterio, as :func:`indoortopo.io.read_floorplan`
    reads floorplans; georeferencing is not needed to score and is ignored.

    Examples
    --------
    >>> truth = read_truth("office_a_gt_segmentation.png")  # doctest: +SKIP
    """
    if fmt not in _FORMATS:
        raise ArgumentError(f"fmt must be one of 'lines', 'labels', 'colour'; got {fmt!r}")
    try:
        p = Path(os.fspath(path)).expanduser()
    except TypeError:
        raise ArgumentError(f"path must be a file path (str or os.PathLike), got {path!r}") from None
    if not p.is_file():
        what = "is a folder" if p.is_dir() else "does not exist"
        raise InputFileError(f"ground-truth file {p} {what}; give a raster file")

    from . import io as _io  # lazy: rasterio is only needed here

    with _io.OpenRaster(p) as opened:
        ds = opened.ds
        count, dtypes = ds.count, ds.dtypes
        if count == 0:
            raise FormatError(f"raster {p} has no bands")
        _io.memory_check((ds.height, ds.width), 16, what=f"reading {p}")
        try:
            data = ds.read()
            palette = _io.raster_palette(ds) if count == 1 else None
            valid = ds.read_masks(1) != 0 if fmt == "labels" else None
        except _io.RASTERIO_ERRORS as exc:
            raise FormatError(f"cannot read the pixels of {p} ({exc})") from None
    if not all(np.issubdtype(np.dtype(dt), np.integer) for dt in dtypes):
        raise FormatError(f"ground truth {p} must have integer pixels, got {', '.join(dtypes)}")

    if fmt == "labels":
        if count != 1:
            raise FormatError(
                f"a label ground truth must have one band, {p} has {count}; "
                "use fmt='colour' for a colour image"
            )
        labels = data[0]
        if np.issubdtype(labels.dtype, np.signedinteger) and labels.size and labels.min() < 0:
            raise FormatError(f"label raster {p} has negative values; 0 must mean 'not a room'")
        return np.where(valid, labels, 0)

    if count == 1 and palette is not None:
        lut = np.zeros((256 if data.dtype == np.uint8 else 65536, 4), dtype=np.uint8)
        lut[:, 3] = 255
        for k, entry in palette.items():
            if 0 <= k < lut.shape[0]:
                lut[k, : len(entry)] = entry
        rgba = lut[data[0].astype(np.intp)]
    elif count in (3, 4):
        rgba = np.moveaxis(data, 0, 2)
    elif fmt == "lines" and count in (1, 2):
        grey = data[0].astype(np.int64)
        if count == 2:
            grey = np.where(data[1] != 0, grey, 0)
        if data.dtype == np.uint16:
            grey = grey * 255 // 65535
        return truth_from_lines(grey)
    else:
        raise FormatError(
            f"colour ground truth {p} must be RGB, RGBA or a palette image, it has {count} band(s)"
            + ("; use fmt='labels' for a label raster" if count == 1 else "")
        )
    if fmt == "lines":
        if rgba.dtype == np.uint16:
            rgba = (rgba.astype(np.int64) * 255 // 65535)
        return truth_from_lines(rgba)
    if rgba.dtype != np.uint8:
        raise FormatError(f"colour ground truth {p} must be 8-bit, got {rgba.dtype}")
    return truth_from_colours(rgba)
