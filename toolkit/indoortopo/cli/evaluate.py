"""``indoortopo evaluate``: score a room label raster against a ground truth."""

from pathlib import Path

from ..errors import InputFileError
from . import options

__all__ = []


def add_arguments(p):
    options.describe(
        p, "Score a predicted room segmentation (a label raster such as the --labels "
           "output of 'indoortopo rooms') against a ground truth: recall and precision "
           "of Bormann et al. 2016 (per room / per segment, and pixel-weighted), greedy "
           "one-to-one IoU matching with mean IoU and F1 at IoU >= 0.5, and counts of "
           "over- and under-segmented rooms.  Regions of MIN_SIZE pixels or less are "
           "ignored on both sides.",
        "ground-truth formats:\n  lines   rooms white, borders drawn as dark lines "
        "(the IPA data set)\n  labels  integer label raster, 0 = not a room\n"
        "  colour  one RGB colour per room\n\nexample:\n  indoortopo evaluate "
        "rooms.tif office_a_gt_segmentation.png --gt-format lines -o scores.json")
    p.add_argument("predicted", metavar="PRED", help="predicted room label raster")
    p.add_argument("truth", metavar="GT", help="ground-truth raster")
    p.add_argument("--gt-format", default="lines", choices=("lines", "labels", "colour"),
                   help="how the ground truth is drawn (default: lines)")
    p.add_argument("--min-size", type=int, default=100, metavar="PX",
                   help="ignore regions of this many pixels or fewer (default 100)")
    options.output(p, metavar="SCORES.json", help="also write the scores as JSON", required=False)
    p.set_defaults(run=run)


def run(args, progress):
    from .. import io  # lazy: start-up: the command's work, not its parser
    from ..evaluate import evaluate, read_truth  # lazy: start-up: the command's work, not its parser
    if args.output:
        io.check_output_path(args.output, "json")
    progress(0.0, f"reading {args.predicted} and {args.truth}")
    predicted = Path(args.predicted).expanduser()
    if not predicted.is_file():  # read_truth would call it the ground-truth file
        what = "is a folder" if predicted.is_dir() else "does not exist"
        raise InputFileError(f"predicted label raster PRED {predicted} {what}; give the labels "
                             "written by 'indoortopo rooms PLAN -o ROOMS.gpkg --labels PRED.tif'")
    pred = read_truth(predicted, fmt="labels")
    truth = read_truth(args.truth, fmt=args.gt_format)
    scores = evaluate(pred, truth, min_size=args.min_size)
    d = scores.as_dict()
    for k, v in d.items():
        print(f"{k:>16}  {v:.4f}" if isinstance(v, float) else f"{k:>16}  {v}")
    if args.output:
        io.write_json(args.output, d)
    progress(1.0, "done")
    return scores
