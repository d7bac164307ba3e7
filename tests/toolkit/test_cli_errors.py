"""Toolkit errors reach the command line in the flags the user typed, not in Python syntax.

The toolkit names arguments as data (:class:`indoortopo.errors.Message` with
:class:`~indoortopo.errors.Arg` references); ``str(exc)`` keeps the Python
spelling for Python users, the CLI spells each with the command's own option.
"""

import pickle
import re
import warnings

import numpy as np
import pytest
import rasterio
import rasterio.errors
from affine import Affine

from indoortopo import cli, io, synthetic
from indoortopo.cli import options
from indoortopo.errors import Arg, ArgumentError, FloorplanError, Message, render

CRS = "EPSG:25832"
#: Python spellings that must never reach the command line: ``name=`` of a toolkit argument.
PYTHON_SYNTAX = re.compile(r"\b(free_threshold|pixel_size|snap_tolerance)\b|\b(invert|unknown|band)=")


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("errs")
    white = d / "white.tif"
    io.write_raster(white, np.full((20, 30), 255, np.uint8), transform=Affine(0.05, 0, 0, 0, -0.05, 1), crs=CRS)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)  # a ROS map image has none
        with rasterio.open(d / "scan.png", "w", driver="PNG", width=4, height=2, count=1, dtype="uint8") as ds:
            ds.write(np.array([[254, 205, 0, 255], [49, 50, 0, 254]], np.uint8), 1)
    (d / "scan.yaml").write_text("image: scan.png\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
                                 "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return {"white": white, "yaml": d / "scan.yaml", "sample": synthetic.sample_path()}


CASES = [
    # bad free threshold: nothing is free at 300 on an 8-bit plan
    (["rooms", "{sample}", "--free-threshold", "300"],
     ["no free pixel with --free-threshold 300", "check the threshold or try --invert"]),
    # invert on a plan: white everywhere, inverted nothing is free
    (["rooms", "{white}", "--invert"], ["no free pixel with --free-threshold 250", "try without --invert"]),
    # the same plan not inverted: every pixel is free
    (["rooms", "{white}"], ["every pixel is free with --free-threshold 250", "try --invert",
                            "raise --free-threshold"]),
    # snap tolerance: a start point in the wall at the plan's corner, 0.2574 m from free space
    (["route", "{sample}", "--from", "413000.1", "5318000", "--to", "413010", "5317990",
      "--snap-tolerance", "0.25"], ["more than --snap-tolerance 0.25", "raise --snap-tolerance"]),
    (["route", "{sample}", "--from", "413010", "5317990", "--to", "413020", "5317990",
      "--snap-tolerance", "-1"], ["--snap-tolerance must be a finite number >= 0"]),
    # an unknown grey for a ROS map, whose thresholds decide the unknown space
    (["rooms", "{yaml}", "--unknown", "205"], ["--unknown 205 does not apply to the ROS map YAML",
                                               "remove the option"]),
    (["rooms", "{yaml}", "--free-threshold", "10"], ["--free-threshold does not apply to the ROS map YAML"]),
    # pixel size on a georeferenced plan, and a negative one
    (["rooms", "{sample}", "--pixel-size", "0.5"], ["--pixel-size 0.5 conflicts with the georeferencing",
                                                    "remove --pixel-size"]),
    (["rooms", "{sample}", "--pixel-size", "-1"], ["--pixel-size must be a positive number"]),
    (["rooms", "{sample}", "--band", "3"], ["--band 3 is out of range"]),
]


@pytest.mark.parametrize("argv, expected", CASES, ids=[" ".join(c[0][:1] + c[0][2:]) for c in CASES])
def test_toolkit_errors_name_the_flag(argv, expected, files, tmp_path, capsys):
    out = tmp_path / ("r.gpkg" if argv[0] == "route" else "rooms.gpkg")
    argv = [a.format(**files) for a in argv] + ["-o", str(out), "-q"]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"indoortopo {argv[0]}: error: ")
    for text in expected:
        assert text in err, err
    assert PYTHON_SYNTAX.search(err) is None, err
    assert not out.exists()


def test_python_users_keep_the_argument_names(files):
    with pytest.raises(FloorplanError, match=r"free_threshold=300; check the threshold or try invert=True"):
        io.read_floorplan(files["sample"], free_threshold=300)
    with pytest.raises(ArgumentError, match=r"^unknown=205 does not apply to the ROS map YAML") as info:
        io.read_floorplan(files["yaml"], unknown=205)
    assert [a.name for a in info.value.arguments] == ["unknown"]
    with pytest.raises(ArgumentError, match=r"pixel_size=0.5 conflicts .*; remove pixel_size=$") as info:
        io.read_floorplan(files["sample"], pixel_size=0.5)
    given, named = info.value.arguments
    assert (given.name, given.value, named.name, named.has_value) == ("pixel_size", 0.5, "pixel_size", False)


def test_message_survives_pickling():
    """Errors cross process boundaries (Dask workers of a batch) with their argument references."""
    exc = FloorplanError(Message("plan has no free pixel with ", Arg("free_threshold", 250.0, fmt="g"),
                                 "; try ", Arg("invert", True)))
    back = pickle.loads(pickle.dumps(exc))
    assert type(back) is FloorplanError and str(back) == str(exc) == (
        "plan has no free pixel with free_threshold=250; try invert=True")
    assert render(back, lambda a: a.name.upper()) == "plan has no free pixel with FREE_THRESHOLD; try INVERT"
    assert [(a.name, a.value_text()) for a in back.arguments] == [("free_threshold", "250"), ("invert", "True")]


def test_plain_messages_and_unknown_arguments_keep_their_text():
    assert render(ArgumentError("tau must be >= 0"), lambda a: "--tau") == "tau must be >= 0"
    assert ArgumentError("tau must be >= 0").arguments == ()
    exc = ArgumentError(Message(Arg("room_options", bare=True), " has no 'x'"))
    assert render(exc, lambda a: None) == "room_options has no 'x'"


def test_spelling_comes_from_the_command_s_option_table():
    parser = cli._parser(["route"])
    leaf = parser._subparsers._group_actions[0].choices["route"]
    spell = options.spelling(leaf, cli.ARGUMENT_ALIASES["route"])
    assert spell(Arg("snap_tolerance", 0.25, fmt="g")) == "--snap-tolerance 0.25"
    assert spell(Arg("snap_tolerance", bare=True)) == "--snap-tolerance"
    assert spell(Arg("invert", True)) == "--invert"
    assert spell(Arg("invert", False)) == "without --invert"
    assert spell(Arg("openings", False)) == "--no-openings"  # a --x/--no-x pair
    assert spell(Arg("openings", True)) == "--openings"
    assert spell(Arg("band", 2.0, fmt="g")) == "--penalty-band 2"  # route's alias
    assert spell(Arg("room_options")) is None  # no flag: the message keeps the Python name
    rooms = parser._subparsers._group_actions[0].choices["rooms"]
    assert rooms._actions == [a for a in rooms._actions if a.dest == "help"]  # not built: lazy
