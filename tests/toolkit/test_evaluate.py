import json
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from indoortopo.errors import ArgumentError, FormatError, InputFileError
from indoortopo.evaluate import (
    SegmentationScores,
    evaluate,
    read_truth,
    truth_from_colours,
    truth_from_lines,
)

SCORES = ("recall", "precision", "recall_pixel", "precision_pixel", "mean_iou", "f1")


def two_rooms():
    """Two 10 x 10 rooms side by side (labels 1 and 2), a 1-pixel wall column between them."""
    gt = np.zeros((12, 23), dtype=np.int32)
    gt[1:11, 1:11] = 1
    gt[1:11, 12:22] = 2
    return gt


def test_perfect_segmentation_scores_one():
    gt = two_rooms()
    pred = np.where(gt > 0, 3 - gt + 10, 0)  # other label values, same regions
    s = evaluate(pred, gt, min_size=10)
    assert isinstance(s, SegmentationScores)
    for key in SCORES:
        assert getattr(s, key) == 1.0, key
    assert (s.n_rooms, s.n_segments, s.n_matched) == (2, 2, 2)
    assert (s.over_segmented, s.under_segmented) == (0, 0)
    assert s.per_room["room"].tolist() == [1, 2]
    assert s.per_room["segment"].tolist() == [12, 11]
    assert s.per_room["size"].tolist() == [100, 100]
    assert s.per_room["iou"].tolist() == [1.0, 1.0]


def test_room_split_in_two_halves():
    gt = two_rooms()
    pred = gt.copy()
    pred[1:11, 6:11] = 3  # room 1 split into columns 1..5 (label 1) and 6..10 (label 3)
    s = evaluate(pred, gt, min_size=10)
    # recall: room 1 -> 50/100, room 2 -> 1; precision: every segment inside one room
    assert s.recall == pytest.approx(0.75)
    assert s.precision == 1.0
    assert s.recall_pixel == pytest.approx(150 / 200)
    assert s.precision_pixel == 1.0
    # IoU of each half with room 1 is 50 / 100 = 0.5: one half is matched (and counts, >= 0.5)
    assert s.mean_iou == pytest.approx((0.5 + 1.0) / 2)
    assert s.n_matched == 2 and s.n_segments == 3
    assert s.f1 == pytest.approx(2 * 2 / (2 + 3))
    assert s.per_room["iou"].tolist() == [0.5, 1.0]
    # the matched half is the one with the smaller label (tie on IoU and overlap)
    assert s.per_room["segment"].tolist() == [1, 2]
    # room 1 has a match of IoU 0.5 (good), so it is not counted as over-segmented
    assert s.over_segmented == 0


def test_one_room_in_three_parts_is_over_segmented():
    gt = np.zeros((10, 32), dtype=np.int32)
    gt[1:9, 1:31] = 1  # 8 x 30 = 240 px
    pred = gt.copy()
    pred[1:9, 11:21] = 2
    pred[1:9, 21:31] = 3  # three thirds of 80 px: IoU 1/3 each
    s = evaluate(pred, gt, min_size=10)
    assert s.recall == pytest.approx(1 / 3)
    assert s.precision == 1.0
    assert s.mean_iou == pytest.approx(1 / 3)
    assert (s.n_matched, s.f1) == (0, 0.0)
    assert (s.over_segmented, s.under_segmented) == (1, 0)
    assert s.per_room["segment"].tolist() == [1]


def test_two_rooms_merged():
    gt = two_rooms()
    pred = (gt > 0).astype(np.int32)  # one segment over both rooms (200 px)
    s = evaluate(pred, gt, min_size=10)
    assert s.recall == 1.0
    assert s.precision == pytest.approx(0.5)
    assert s.precision_pixel == pytest.approx(0.5)
    # the segment matches one room with IoU 100 / 200; the other room stays unmatched
    assert s.mean_iou == pytest.approx((0.5 + 0.0) / 2)
    assert s.n_matched == 1
    assert s.f1 == pytest.approx(2 * 1 / 3)
    assert s.per_room["segment"].tolist() == [1, 0]
    assert s.per_room["best_iou"].tolist() == [0.5, 0.5]
    assert s.under_segmented == 0  # the match (IoU 0.5) is good


def test_three_rooms_merged_is_under_segmented_and_swapping_swaps_counts():
    gt = np.zeros((10, 32), dtype=np.int32)
    gt[1:9, 1:11], gt[1:9, 11:21], gt[1:9, 21:31] = 1, 2, 3
    pred = (gt > 0).astype(np.int32)
    s = evaluate(pred, gt, min_size=10)
    assert (s.over_segmented, s.under_segmented) == (0, 1)
    assert s.precision == pytest.approx(1 / 3)
    back = evaluate(gt, pred, min_size=10)
    assert (back.over_segmented, back.under_segmented) == (1, 0)
    assert back.recall == pytest.approx(s.precision)
    assert back.precision == pytest.approx(s.recall)


def test_segment_spilling_into_walls_loses_precision_not_recall():
    gt = np.zeros((12, 12), dtype=np.int32)
    gt[1:11, 1:11] = 1
    pred = np.ones_like(gt)  # the segment also covers the 44 wall pixels
    s = evaluate(pred, gt, min_size=10)
    assert s.recall == 1.0
    assert s.precision == pytest.approx(100 / 144)
    assert s.mean_iou == pytest.approx(100 / 144)


def test_regions_of_at_most_min_size_are_ignored_on_both_sides():
    gt = two_rooms()
    gt[0, 0:5] = 7  # a 5-pixel "room": ignored
    pred = gt.copy()
    pred[0, 0:5] = 0
    pred[5, 5] = 9  # a 1-pixel segment inside room 1: ignored
    s = evaluate(pred, gt, min_size=5)
    assert (s.n_rooms, s.n_segments) == (2, 2)
    assert s.per_room["room"].tolist() == [1, 2]
    # room 1 lost one pixel to the ignored segment
    assert s.recall == pytest.approx((99 / 100 + 1) / 2)
    assert s.precision == 1.0
    # with min_size=4 the 5-pixel room counts and is missed
    s4 = evaluate(pred, gt, min_size=4)
    assert s4.n_rooms == 3 and s4.per_room["recall"].tolist()[2] == 0.0


def test_region_of_exactly_min_size_is_ignored():
    gt = np.zeros((4, 10), dtype=np.int32)
    gt[0] = 1  # 10 px
    gt[2, :6] = 2  # 6 px
    s = evaluate(gt, gt, min_size=6)
    assert s.n_rooms == 1 and s.per_room["room"].tolist() == [1]


def test_no_segment_scores_zero():
    gt = two_rooms()
    s = evaluate(np.zeros_like(gt), gt, min_size=10)
    assert s.n_segments == 0
    for key in SCORES:
        assert getattr(s, key) == 0.0, key
    assert s.per_room["segment"].tolist() == [0, 0]


def test_greedy_matching_takes_highest_iou_first():
    # room A (cols 0..9) and room B (cols 10..13); segment 1 = A + B's first column, segment 2 = rest of B
    gt = np.zeros((10, 14), dtype=np.int32)
    gt[:, :10], gt[:, 10:] = 1, 2
    pred = np.full_like(gt, 2)
    pred[:, :11] = 1
    s = evaluate(pred, gt, min_size=5)
    # IoU(1, A) = 100/110, IoU(2, B) = 30/40, IoU(1, B) = 10/140
    assert s.per_room["segment"].tolist() == [1, 2]
    np.testing.assert_allclose(s.per_room["iou"], [100 / 110, 30 / 40])
    assert s.n_matched == 2 and s.f1 == 1.0
    # matching is one-to-one
    seg = s.per_room["segment"]
    assert len(set(seg[seg > 0].tolist())) == np.count_nonzero(seg)


def test_large_and_sparse_label_values():
    gt = two_rooms().astype(np.int64)
    pred = np.where(gt == 1, 2**40, np.where(gt == 2, 7, 0))
    s = evaluate(pred, gt * 1_000_000_007, min_size=10)
    assert s.f1 == 1.0 and s.per_room["segment"].tolist() == [2**40, 7]
    assert s.per_room["room"].tolist() == [1_000_000_007, 2_000_000_014]


def test_accepts_bool_and_rooms_like_objects():
    gt = two_rooms()

    class Result:
        labels = gt

    assert evaluate(Result(), gt, min_size=10).f1 == 1.0
    assert evaluate(gt > 0, gt > 0, min_size=10).recall == 1.0


def test_as_dict_is_plain_and_json_ready():
    gt = two_rooms()
    d = evaluate(gt, gt, min_size=10).as_dict()
    assert "per_room" not in d
    assert all(type(v) is float for k, v in d.items() if k in SCORES)
    assert all(type(d[k]) is int for k in ("n_rooms", "n_segments", "n_matched", "over_segmented", "under_segmented"))
    assert json.loads(json.dumps(d)) == d


def test_shape_mismatch_names_both_shapes():
    with pytest.raises(ArgumentError, match=r"predicted has shape \(3, 4\) but truth has shape \(4, 3\)"):
        evaluate(np.ones((3, 4), int), np.ones((4, 3), int), min_size=0)


def test_empty_truth_is_an_error():
    with pytest.raises(ArgumentError, match="truth has no room of more than min_size=100"):
        evaluate(np.ones((5, 5), int), np.zeros((5, 5), int))
    with pytest.raises(ArgumentError, match="no room of more than min_size=100"):
        evaluate(np.ones((5, 5), int), np.ones((5, 5), int))  # 25 px <= 100


@pytest.mark.parametrize(
    "pred, truth, kwargs, match",
    [
        (np.ones((3, 3)), np.ones((3, 3), int), {}, "predicted must hold integer room labels"),
        (np.ones((3, 3), int), -np.ones((3, 3), int), {}, "truth has negative labels"),
        (np.ones(9, int), np.ones(9, int), {}, "predicted must be a 2-D"),
        (np.ones((3, 3), int), np.ones((3, 3), int), {"min_size": -1}, "min_size must be >= 0"),
        (np.ones((3, 3), int), np.ones((3, 3), int), {"min_size": 1.5}, "min_size must be an integer"),
    ],
)
def test_invalid_arguments(pred, truth, kwargs, match):
    with pytest.raises(ArgumentError, match=match):
        evaluate(pred, truth, **kwargs)


# ---------------------------------------------------------------- ground truths


def test_truth_from_lines_splits_at_drawn_borders_and_walls():
    img = np.full((5, 9), 255, dtype=np.uint8)
    img[0, :] = img[-1, :] = 0  # walls
    img[:, 4] = 128  # a grey border line: not > 250
    img[2, 1] = 250  # exactly 250 is not room interior
    labels = truth_from_lines(img)
    assert labels.dtype == np.int32
    assert labels[0].tolist() == [0] * 9 and labels[:, 4].tolist() == [0] * 5
    assert set(np.unique(labels[1:4, :4])) == {0, 1} and labels[2, 1] == 0
    assert set(np.unique(labels[1:4, 5:])) == {2}


def test_truth_from_lines_is_8_connected():
    img = np.zeros((4, 4), dtype=np.uint8)
    img[0, 0] = img[1, 1] = img[3, 3] = 255  # diagonal neighbours join
    labels = truth_from_lines(img)
    assert labels[0, 0] == labels[1, 1] == 1 and labels[3, 3] == 2


def test_truth_from_lines_rgb_uses_luma_and_alpha():
    rgba = np.full((2, 3, 4), 255, dtype=np.uint8)
    rgba[0, 0, :3] = (255, 255, 200)  # luma 249: border
    rgba[1, 2, 3] = 0  # transparent: not a room
    labels = truth_from_lines(rgba)
    assert labels.tolist() == [[0, 1, 1], [1, 1, 0]]
    assert truth_from_lines(rgba[..., :3]).tolist() == [[0, 1, 1], [1, 1, 1]]


def test_truth_from_colours():
    img = np.zeros((3, 6, 3), dtype=np.uint8)
    img[:, 0:2] = (10, 200, 30)
    img[:, 2:4] = (255, 255, 255)  # white: not a room
    img[0, 4:] = (251, 252, 253)  # near-white: not a room
    img[1:, 4:] = (10, 200, 31)  # another colour
    img[0, 1] = (128, 128, 128)
    labels = truth_from_colours(img)
    assert labels.tolist() == [[1, 2, 0, 0, 0, 0], [1, 1, 0, 0, 3, 3], [1, 1, 0, 0, 3, 3]]
    walls_grey = truth_from_colours(img, ignore=[(128, 128, 128)])
    assert walls_grey[0, 1] == 0 and walls_grey[1, 4] == 2


def test_truth_from_colours_same_colour_is_one_room_and_alpha_zero_is_none():
    img = np.zeros((1, 5, 4), dtype=np.uint8)
    img[0, 0] = img[0, 4] = (9, 9, 9, 255)
    img[0, 2] = (9, 9, 9, 0)
    assert truth_from_colours(img).tolist() == [[1, 0, 0, 0, 1]]


@pytest.mark.parametrize(
    "func, arg, match",
    [
        (truth_from_colours, np.zeros((3, 3), np.uint8), r"rgb must be a \(rows, cols, 3\|4\) colour image"),
        (truth_from_colours, np.zeros((3, 3, 3)), "integer"),
        (truth_from_colours, np.full((3, 3, 3), 300), "8-bit"),
        (truth_from_lines, np.zeros((3, 3, 2), np.uint8), "image_grey must be"),
    ],
)
def test_truth_parsers_reject_bad_images(func, arg, match):
    with pytest.raises(ArgumentError, match=match):
        func(arg)


def test_truth_from_colours_rejects_bad_ignore():
    with pytest.raises(ArgumentError, match=r"ignore must hold \(r, g, b\) triples"):
        truth_from_colours(np.zeros((2, 2, 3), np.uint8), ignore=[5])


# ---------------------------------------------------------------- read_truth


def _write(path, bands):
    import rasterio
    from rasterio.errors import NotGeoreferencedWarning

    bands = np.asarray(bands)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotGeoreferencedWarning)
        with rasterio.open(
            path, "w", driver="PNG" if path.suffix == ".png" else "GTiff",
            width=bands.shape[2], height=bands.shape[1], count=bands.shape[0], dtype=bands.dtype.name,
        ) as ds:
            ds.write(bands)
    return path


def test_read_truth_lines_grey_and_rgb(tmp_path):
    grey = np.full((4, 7), 255, dtype=np.uint8)
    grey[:, 3] = 0
    expected = truth_from_lines(grey)
    assert read_truth(_write(tmp_path / "g.png", grey[None])).tolist() == expected.tolist()
    rgb = np.repeat(grey[None], 3, axis=0)
    assert read_truth(_write(tmp_path / "c.png", rgb), fmt="lines").tolist() == expected.tolist()


def test_read_truth_labels_and_colour(tmp_path):
    labels = np.array([[0, 1, 1], [5, 5, 0]], dtype=np.uint16)
    assert read_truth(_write(tmp_path / "l.tif", labels[None]), fmt="labels").tolist() == labels.tolist()
    rgb = np.zeros((2, 3, 3), dtype=np.uint8)  # (rows, cols, channels)
    rgb[:, 0] = (0, 200, 0)
    rgb[1, 1:] = (20, 20, 200)
    out = read_truth(_write(tmp_path / "c.png", np.moveaxis(rgb, 2, 0)), fmt="colour")
    assert out.tolist() == [[1, 0, 0], [1, 2, 2]]
    assert read_truth(tmp_path / "c.png", fmt="color").tolist() == out.tolist()


def test_read_truth_errors(tmp_path):
    with pytest.raises(ArgumentError, match="fmt must be one of 'lines', 'labels', 'colour'; got 'rgb'"):
        read_truth(tmp_path / "x.png", fmt="rgb")
    with pytest.raises(InputFileError, match="ground-truth file .*missing.png does not exist"):
        read_truth(tmp_path / "missing.png")
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not an image")
    with pytest.raises(FormatError, match="cannot read"):
        read_truth(bad)
    grey = _write(tmp_path / "g.png", np.zeros((1, 2, 2), np.uint8))
    with pytest.raises(FormatError, match="fmt='labels'"):
        read_truth(grey, fmt="colour")
    rgb = _write(tmp_path / "c.png", np.zeros((3, 2, 2), np.uint8))
    with pytest.raises(FormatError, match="one band"):
        read_truth(rgb, fmt="labels")


# ---------------------------------------------------------------- invariants

label_maps = arrays(np.int64, st.tuples(st.integers(1, 16), st.integers(1, 16)), elements=st.integers(0, 4))


@settings(max_examples=100, deadline=None)
@given(label_maps, label_maps, st.integers(0, 6))
def test_scores_are_in_unit_interval(pred, truth, min_size):
    rows = min(pred.shape[0], truth.shape[0])
    cols = min(pred.shape[1], truth.shape[1])
    pred, truth = pred[:rows, :cols], truth[:rows, :cols]
    try:
        s = evaluate(pred, truth, min_size=min_size)
    except ArgumentError:
        counts = np.bincount(truth.ravel(), minlength=5)[1:]
        assert not (counts > min_size).any()  # only an empty truth is refused
        return
    for key in SCORES:
        assert 0.0 <= getattr(s, key) <= 1.0, key
    assert s.n_matched <= min(s.n_rooms, s.n_segments)
    assert s.over_segmented <= s.n_rooms and s.under_segmented <= s.n_segments
    assert s.per_room.shape == (s.n_rooms,)
    seg = s.per_room["segment"]
    assert len(set(seg[seg > 0].tolist())) == np.count_nonzero(seg)  # one-to-one
    assert (s.per_room["iou"] <= s.per_room["best_iou"] + 1e-12).all()
    assert s.mean_iou <= s.recall + 1e-12  # IoU <= overlap / room size


@settings(max_examples=100, deadline=None)
@given(label_maps, st.integers(0, 3))
def test_self_evaluation_is_perfect(labels, min_size):
    counts = np.bincount(labels.ravel(), minlength=5)
    keep = np.flatnonzero(counts > min_size)
    keep = keep[keep > 0]
    labels = np.where(np.isin(labels, keep), labels, 0)
    if keep.size == 0:
        with pytest.raises(ArgumentError, match="truth has no room"):
            evaluate(labels, labels, min_size=min_size)
        return
    s = evaluate(labels, labels, min_size=min_size)
    for key in SCORES:
        assert getattr(s, key) == 1.0, key
    assert s.n_rooms == s.n_segments == s.n_matched == keep.size
    assert (s.over_segmented, s.under_segmented) == (0, 0)
    assert s.per_room["segment"].tolist() == s.per_room["room"].tolist()
