"""`swarmhive camera calibrate` as a lab runs it: board views -> camera file -> a scenario and
the camera node that use it; and its bad inputs, each one line, exit 2, nothing written."""

from __future__ import annotations

import shutil

import cv2
import numpy as np
import pytest
import yaml

from swarmhive.cli import main
from swarmhive.config import CameraCalibration, load_scenario
from swarmhive.vision.calibration import BoardFinder
from tests.test_bad_input import assert_refused
from tests.vision.charuco_views import BOARD, TRUE_K, render_views, write_views


@pytest.fixture(scope="module")
def frames():
    return render_views()


@pytest.fixture(scope="module")
def views_folder(tmp_path_factory, frames):
    folder = tmp_path_factory.mktemp("views")
    write_views(folder, frames)
    (folder / "notes.txt").write_text("board views of the leader camera\n")  # not an image
    return folder


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_a_folder_of_views_becomes_the_camera_a_scenario_uses(tmp_path, capsys, views_folder,
                                                             frames, monkeypatch):
    lab = tmp_path / "lab"
    lab.mkdir()
    camera_file = lab / "leader_camera.yaml"
    code, out, err = run(capsys, "camera", "calibrate", "--images", str(views_folder),
                         "--out", str(camera_file))
    assert code == 0, err
    lines = out.splitlines()
    assert sum(line.startswith("view_") for line in lines) == len(frames)
    assert f"{len(frames)} of {len(frames)} views used: RMS reprojection error" in out
    calibration = CameraCalibration.model_validate(yaml.safe_load(camera_file.read_text()))
    assert abs(calibration.fx_px / TRUE_K[0, 0] - 1) < 0.005
    assert abs(calibration.cy_px - TRUE_K[1, 2]) < 1.0
    assert calibration.board == BOARD and calibration.views == len(frames)
    assert calibration.rms_px is not None and calibration.rms_px < 0.2

    # A scenario beside the camera file names it relative to itself, and loads from anywhere.
    (lab / "lab.yaml").write_text("base: paper\nname: lab\ncamera:\n"
                                  "  calibration: leader_camera.yaml\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    code, out, err = run(capsys, "scenario", "check", str(lab / "lab.yaml"))
    assert code == 0 and out.startswith("ok: lab"), err
    scenario = load_scenario(lab / "lab.yaml")
    assert scenario.camera.calibration == calibration
    # and the resolved scenario carries the numbers, not the path: a flight log replays it
    code, out, _ = run(capsys, "scenario", "show", "--resolved", str(lab / "lab.yaml"))
    resolved = yaml.safe_load(out)["camera"]["calibration"]
    assert resolved["fx_px"] == calibration.fx_px and "leader_camera" not in out


def test_the_printed_board_is_the_board_the_command_finds(tmp_path, capsys):
    png = tmp_path / "board.png"
    code, out, err = run(capsys, "camera", "calibrate", "--board-png", str(png), "--dpi", "150")
    assert code == 0, err
    assert "print at 100 % scale" in out
    board = cv2.imread(str(png), cv2.IMREAD_GRAYSCALE)
    squares_px = round(BOARD.square_m * 1000 / 25.4 * 150)
    assert board.shape == ((BOARD.squares_y + 1) * squares_px, (BOARD.squares_x + 1) * squares_px)
    view = BoardFinder(BOARD).find(board, "print")
    assert view is not None and view.corners == (BOARD.squares_x - 1) * (BOARD.squares_y - 1)


def test_a_recorded_video_is_calibrated_as_a_live_camera(tmp_path, capsys, frames):
    video = tmp_path / "board.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 30, (640, 480), False)
    for frame in frames:
        writer.write(frame)
    writer.release()
    camera_file = tmp_path / "camera.yaml"
    code, out, err = run(capsys, "camera", "calibrate", "--device", str(video), "--frames",
                         str(len(frames)), "--out", str(camera_file))
    assert code == 0, err
    assert f"view {len(frames)} of {len(frames)}" in out
    calibration = CameraCalibration.model_validate(yaml.safe_load(camera_file.read_text()))
    assert abs(calibration.fx_px / TRUE_K[0, 0] - 1) < 0.01  # JPEG-compressed views


def _refused(tmp_path, capsys, *args: str, names=()) -> str:
    out = tmp_path / "camera.yaml"
    code, _, err = run(capsys, "camera", "calibrate", "--out", str(out), *args)
    line = assert_refused(code, err, *names)
    assert not out.exists(), "a camera file was written for bad input"
    return line


def test_an_empty_folder_is_refused(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    _refused(tmp_path, capsys, "--images", str(empty), names=("--images", "no images"))


def test_an_unreadable_image_is_refused_by_name(tmp_path, capsys, views_folder):
    folder = tmp_path / "views"
    shutil.copytree(views_folder, folder)
    (folder / "view_05.png").write_bytes(b"\x89PNG\r\n\x1a\n not really")
    _refused(tmp_path, capsys, "--images", str(folder), names=("cannot read", "view_05.png"))


def test_too_few_views_are_refused(tmp_path, capsys, frames):
    folder = tmp_path / "few"
    write_views(folder, [*frames[:3], np.full_like(frames[0], 120)])
    board_png = tmp_path / "board.png"
    line = _refused(tmp_path, capsys, "--images", str(folder), "--board-png", str(board_png),
                    names=("3 usable board views", "at least 8"))
    assert not board_png.exists(), line


def test_images_of_two_sizes_are_refused(tmp_path, capsys, frames):
    folder = tmp_path / "mixed"
    write_views(folder, [frames[0], cv2.resize(frames[1], (320, 240))])
    _refused(tmp_path, capsys, "--images", str(folder), names=("view_01.png", "320x240"))


@pytest.mark.parametrize(("args", "names"), [
    ((), ("--images", "--device")),
    (("--images", "x", "--device", "0"), ("not both",)),
    (("--device", "no_such_video.avi"), ("--device", "no_such_video.avi")),
    (("--device", "97"), ("--device", "cannot open")),
    (("--marker-mm", "30"), ("--marker-mm", "--square-mm")),
    (("--square-mm", "nan"), ("--square-mm",)),
    (("--squares-x", "2"), ("--squares-x",)),
    (("--dictionary", "DICT_9X9_1"), ("dictionary", "DICT_9X9_1")),
    (("--squares-x", "20", "--squares-y", "20", "--dictionary", "DICT_4X4_50"),
     ("DICT_4X4_50", "200")),
    (("--device", "0", "--frames", "3"), ("--frames", "--min-views")),
    (("--min-views", "2"), ("--min-views",)),
])
def test_bad_options_are_one_line(tmp_path, capsys, args, names):
    _refused(tmp_path, capsys, *args, names=names)


def test_out_must_be_a_file_in_a_folder_that_exists(tmp_path, capsys, views_folder):
    for out in (tmp_path / "missing" / "camera.yaml", tmp_path):
        code, _, err = run(capsys, "camera", "calibrate", "--images", str(views_folder),
                           "--out", str(out))
        assert_refused(code, err, "--out")
    assert not (tmp_path / "missing").exists()


def test_the_camera_node_refuses_a_camera_file_of_another_size(tmp_path, capsys):
    camera_file = tmp_path / "camera.yaml"
    camera_file.write_text("width_px: 1280\nheight_px: 720\nfx_px: 1000.0\nfy_px: 1000.0\n"
                           "cx_px: 640.0\ncy_px: 360.0\n")
    code, _, err = run(capsys, "camera-node", "--source", "97", "--calibration",
                       str(camera_file))
    assert_refused(code, err, "--calibration", "camera.calibration", "1280x720", "640x480")
    code, _, err = run(capsys, "camera-node", "--source", "97", "--calibration",
                       str(tmp_path / "none.yaml"))
    assert_refused(code, err, "--calibration", "cannot read", "none.yaml")
