"""``indoortopo positioning simulate|train|predict``: room-level Wi-Fi positioning."""

import warnings

from . import options

__all__ = []

_FP_HELP = """\
fingerprints:
  A point layer (GeoPackage layer 'fingerprints' or the only layer, Shapefile ...)
  or a CSV table with x/y columns.  Wide format: one field per access point
  with RSSI in dBm (fields named like ap_1, AP12, WAP001 or MAC addresses, or
  --ap-prefix); long format: one row per (point, ap, rssi).  Not heard = NULL
  or the --missing sentinel (default 100, as in UJIIndoorLoc)."""


def _fp_options(p, positions=True):
    g = p.add_argument_group("fingerprint options")
    g.add_argument("--fp-layer", metavar="NAME", help="layer of the fingerprint file")
    g.add_argument("--format", default="auto", choices=("auto", "wide", "long"),
                   help="table layout (default: auto)")
    g.add_argument("--ap-prefix", metavar="PREFIX", help="access point fields start with PREFIX")
    g.add_argument("--missing", type=float, action="append", metavar="VALUE",
                   help="RSSI value meaning 'not heard' (repeatable; default 100)")
    g.add_argument("--track-field", default="track", metavar="FIELD",
                   help="survey track field (default: track)")
    g.add_argument("--floor", metavar="FLOOR", help="use only the fingerprints of this floor")
    g.add_argument("--floor-field", default="floor", metavar="FIELD", help="floor field (default: floor)")
    g.add_argument("--x", dest="x_field", default="x", metavar="FIELD", help="x field of a CSV (default: x)")
    g.add_argument("--y", dest="y_field", default="y", metavar="FIELD", help="y field of a CSV (default: y)")
    g.add_argument("--crs", metavar="CRS", help="CRS of CSV coordinates (default: the rooms' CRS)")


def _read_fp(args):
    from ..positioning import read_fingerprints  # lazy: start-up: the command's work, not its parser
    return read_fingerprints(
        args.fingerprints, layer=args.fp_layer, format=args.format, ap_prefix=args.ap_prefix,
        missing=args.missing if args.missing else 100, track_field=args.track_field,
        floor=args.floor, floor_field=args.floor_field, x_field=args.x_field, y_field=args.y_field,
        crs=args.crs)


def _simulate(args, progress):
    from .. import io  # lazy: start-up: the command's work, not its parser
    from ..topology.jobs import rooms_job  # lazy: start-up: the command's work, not its parser
    from ..positioning.simulate import simulate_survey  # lazy: start-up: the command's work, not its parser
    io.check_output_path(args.output, "vector")
    if args.rooms_output:
        io.check_output_path(args.rooms_output, "vector")
    progress(0.0, f"reading {args.plan}")
    plan = options.read_plan(args)
    result = rooms_job(plan, progress=lambda f, m: progress(0.4 * f, m))
    survey = simulate_survey(
        plan, rooms=result, n_access_points=args.access_points, rooms_per_ap=args.rooms_per_ap,
        wall_db=args.wall_db, shadowing_db=args.shadowing, threshold=args.threshold,
        tx_power=args.tx_power, path_loss_exponent=args.exponent, n_tracks=args.tracks,
        points_per_room=args.points_per_room, rooms_per_track=args.rooms_per_track, step=args.step,
        missing=args.missing_value, seed=args.seed, progress=lambda f, m: progress(0.4 + 0.5 * f, m))
    written = io.write_layers(args.output, survey.layers)
    if args.rooms_output:
        written += io.write_layers(args.rooms_output, result.layers)
    progress(1.0, f"{len(survey.fingerprints)} fingerprints, {len(survey.access_points)} access "
                  f"points; wrote " + ", ".join(map(str, written)))
    return survey


def _train(args, progress):
    from .. import io  # lazy: start-up: the command's work, not its parser
    from ..positioning import OutsideRoomsWarning, label_fingerprints, read_rooms, train_room_classifier  # lazy: start-up: the command's work, not its parser
    from ..positioning.report import write_report  # lazy: start-up: the command's work, not its parser
    io.check_output_path(args.output, "model")
    if args.report:
        io.check_output_path(args.report, "html")
    if args.validation:
        io.check_output_path(args.validation, "vector")
    progress(0.0, f"reading {args.rooms} and {args.fingerprints}")
    rooms = read_rooms(args.rooms, layer=args.rooms_layer, id_field=args.room_id)
    fp = _read_fp(args)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", OutsideRoomsWarning)
        labelled = label_fingerprints(fp, rooms)
    for w in caught:
        if issubclass(w.category, OutsideRoomsWarning):
            print(f"indoortopo positioning train: warning: {w.message}", flush=True)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    result = train_room_classifier(
        labelled, rooms, classifier=args.classifier, scaling=args.scaling, not_heard=args.not_heard,
        cv=args.cv, n_splits=args.folds, n_clusters=args.clusters, baselines=not args.no_baselines,
        seed=args.seed, progress=lambda f, m: progress(0.05 + 0.8 * f, m))
    print(result.summary(), flush=True)
    written = [result.model.save(args.output)]
    if args.report:
        progress(0.9, "writing the report")
        written.append(write_report(result, args.report))
    if args.validation:
        layers = {"validation": result.validation_layer}
        if len(result.labelled.outside) and result.labelled.outside.xy is not None:
            layers["outside"] = result.outside_layer
        written += io.write_layers(args.validation, layers)
    progress(1.0, "wrote " + ", ".join(map(str, written)))
    return result


def _predict(args, progress):
    from .. import io  # lazy: start-up: the command's work, not its parser
    from ..positioning import load_model  # lazy: start-up: the command's work, not its parser
    io.check_output_path(args.output, "vector")
    if args.counts:
        io.check_output_path(args.counts, "text")
    progress(0.0, f"reading {args.model} and {args.fingerprints}")
    model = load_model(args.model)
    fp = _read_fp(args)
    pred = model.predict(fp)
    written = io.write_layers(args.output, {"predictions": pred.layer, "room_counts": pred.counts_layer})
    if args.counts:
        written.append(io.write_text(args.counts, pred.counts.to_csv(index=False)))
    c = pred.counts
    progress(1.0, f"{len(pred)} fingerprints in {int((c['count'] > 0).sum())} rooms, mean probability "
                  f"{float(pred.probability.mean()):.2f}; wrote " + ", ".join(map(str, written)))
    return pred


def add_arguments(p):
    from ..positioning import CLASSIFIER_NAMES as CLASSIFIERS, CV_GROUPS, SCALINGS  # lazy: start-up: the command's work, not its parser
    options.describe(
        p, "Which room is a Wi-Fi fingerprint from?  Simulate fingerprint surveys, train "
           "a room classifier on fingerprints labelled by a room layer (with grouped "
           "cross-validation and baselines), and predict rooms.",
        "example:\n  indoortopo rooms floor.tif -o rooms.gpkg\n"
               "  indoortopo positioning simulate floor.tif -o fp.gpkg --seed 1\n"
               "  indoortopo positioning train rooms.gpkg fp.gpkg -o model.joblib --report report.html\n"
               "  indoortopo positioning predict model.joblib new_fp.gpkg -o pred.gpkg")
    sub = p.add_subparsers(dest="positioning_command", metavar="ACTION", required=True)

    s = sub.add_parser(
        "simulate", help="simulate a fingerprint survey on a floorplan",
        description="Simulate Wi-Fi fingerprints along random survey tracks through the rooms of "
                    "a plan: log-distance path loss, a loss per wall crossed on the line of sight "
                    "(counted on the raster), log-normal shadowing and a detection threshold.  "
                    "Writes the layers 'fingerprints' (points: fp_id, track, seq, sim_room, one "
                    "field per access point) and 'access_points'.",
        epilog="The rooms are those 'indoortopo rooms PLAN' gives (same ids); --rooms-output "
               "writes them too.\n\nexample:\n  indoortopo positioning simulate floor.tif -o fp.gpkg "
               "--access-points 12 --seed 3",
        formatter_class=options.RawFormatter)
    s.add_argument("plan", metavar="PLAN", help="floorplan raster (metric: distances are in map units)")
    options.output(s, metavar="FP.gpkg", help="output .gpkg, .shp or folder")
    s.add_argument("--access-points", type=int, metavar="N",
                   help="number of access points (default: one per --rooms-per-ap rooms)")
    s.add_argument("--rooms-per-ap", type=int, default=2, metavar="K", help="one access point per K rooms (default 2)")
    options.seed(s)
    s.add_argument("--wall-db", type=float, default=10.0, metavar="DB", help="loss per wall crossed (default 10 dB)")
    s.add_argument("--shadowing", type=float, default=4.0, metavar="DB", help="shadowing std. dev. (default 4 dB)")
    s.add_argument("--threshold", type=float, default=-100.0, metavar="DBM", help="detection threshold (default -100 dBm)")
    s.add_argument("--tx-power", type=float, default=-35.0, metavar="DBM", help="RSSI at 1 m (default -35 dBm)")
    s.add_argument("--exponent", type=float, default=2.2, metavar="N", help="path-loss exponent (default 2.2)")
    s.add_argument("--tracks", type=int, metavar="N", help="survey tracks (default: 2 per room, at least 10)")
    s.add_argument("--rooms-per-track", type=int, default=5, metavar="N", help="rooms per track (default 5)")
    s.add_argument("--points-per-room", type=int, default=6, metavar="N", help="points per room visit (default 6)")
    s.add_argument("--step", type=float, default=1.0, metavar="M", help="distance between points (default 1)")
    s.add_argument("--missing", dest="missing_value", type=float, default=100, metavar="VALUE",
                   help="value written for 'not heard' (default 100)")
    s.add_argument("--rooms-output", metavar="ROOMS.gpkg", help="also write the rooms, doors and adjacency layers")
    options.reading(s)
    s.set_defaults(run=_simulate)

    t = sub.add_parser(
        "train", help="train and validate a room classifier",
        description="Label fingerprints with the room they lie in, cross-validate a classifier "
                    "grouped by survey track (or location cluster), compare it with grid-cell and "
                    "nearest-fingerprint baselines, and save the model trained on all fingerprints.",
        epilog=_FP_HELP + "\n\nexample:\n  indoortopo positioning train rooms.gpkg fp.gpkg -o model.joblib "
               "--classifier rf --report report.html",
        formatter_class=options.RawFormatter)
    t.add_argument("rooms", metavar="ROOMS.gpkg", help="room layer (with its adjacency layer), from 'indoortopo rooms'")
    t.add_argument("fingerprints", metavar="FP", help="survey fingerprints with positions")
    options.output(t, metavar="MODEL.joblib", help="the trained model")
    t.add_argument("--classifier", default="knn", choices=tuple(CLASSIFIERS), help="classifier (default knn)")
    t.add_argument("--scaling", default="positive", choices=SCALINGS, help="RSSI scaling (default positive)")
    t.add_argument("--not-heard", type=float, default=-110.0, metavar="DBM",
                   help="RSSI given to access points not heard (default -110)")
    t.add_argument("--cv", default="track", choices=CV_GROUPS, help="cross-validation groups (default track)")
    t.add_argument("--folds", type=int, default=5, metavar="K", help="cross-validation folds (default 5)")
    t.add_argument("--clusters", type=int, metavar="N", help="location clusters for --cv cluster")
    t.add_argument("--no-baselines", action="store_true", help="skip the baselines")
    options.seed(t)
    t.add_argument("--report", metavar="REPORT.html", help="also write the HTML report")
    t.add_argument("--validation", metavar="OUT.gpkg",
                   help="also write the fingerprints with their cross-validated room (and those outside rooms)")
    t.add_argument("--rooms-layer", metavar="NAME", help="room layer of ROOMS (default rooms)")
    t.add_argument("--room-id", default="room_id", metavar="FIELD", help="room id field (default room_id)")
    _fp_options(t)
    t.set_defaults(run=_train)

    r = sub.add_parser(
        "predict", help="predict the rooms of fingerprints",
        description="Predict the room of each fingerprint with a trained model: layer "
                    "'predictions' (points: fp_id, room_id, prob, runner_up, runner_pr, located; "
                    "fingerprints without a position are put in their room) and layer "
                    "'room_counts' (room polygons with count, share, mean_prob) for the hot-spot "
                    "statistics.",
        epilog=_FP_HELP + "\n\nexample:\n  indoortopo positioning predict model.joblib phones.csv "
               "-o pred.gpkg --counts counts.csv",
        formatter_class=options.RawFormatter)
    r.add_argument("model", metavar="MODEL.joblib", help="model from 'indoortopo positioning train'")
    r.add_argument("fingerprints", metavar="FP", help="fingerprints (positions optional)")
    options.output(r, metavar="PRED.gpkg", help="output .gpkg, .shp or folder")
    r.add_argument("--counts", metavar="COUNTS.csv", help="also write the counts per room as CSV")
    _fp_options(r)
    r.set_defaults(run=_predict)
