"""``toe-walker simulate --model bullet``, through the project's own parser."""

import json

import pytest
from PIL import Image

from toe_env.cli import main

pytestmark = pytest.mark.bullet


def simulate(capsys, *flags):
    """(exit code, stdout, stderr) of ``toe-walker simulate --model bullet FLAGS``."""
    try:
        rc = main(["simulate", "--model", "bullet", *flags])
    except SystemExit as exc:  # refused by the parser
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


def test_text_walk_prints_strikes(capsys):
    rc, out, _ = simulate(capsys, "--steps", "3")
    assert rc == 0
    assert out.count("stance=") == 3 and "walked 3 steps" in out


def test_json_is_one_document(capsys):
    rc, out, _ = simulate(capsys, "--steps", "3", "--json")
    assert rc == 0
    doc = json.loads(out)  # the whole output, not JSON Lines
    assert doc["steps"] == 3 and doc["end"] == "step_limit"
    assert [r["step"] for r in doc["records"]] == [1, 2, 3]


@pytest.mark.parametrize("flags,slope_deg", [(("--slope-deg", "0"), 0.0),
                                             (("--slope-rad", "0.05"), 2.8647889756541165),
                                             ((), 5.5)])
def test_slope_flags_are_the_simulated_slope(capsys, flags, slope_deg):
    rc, out, _ = simulate(capsys, "--steps", "1", "--json", *flags)
    assert rc == 0
    assert json.loads(out)["slope_deg"] == pytest.approx(slope_deg, abs=1e-12)


@pytest.mark.parametrize("flags,name", [(("--param", "k=0.3"), "--param"), (("--planar",), "--planar"),
                                        (("--state", "0", "0", "0", "0", "0", "0"), "--state"),
                                        (("--plot", "x.png"), "--plot")])
def test_analytic_flags_are_refused(capsys, flags, name):
    rc, out, err = simulate(capsys, *flags)
    assert rc == 2 and out == ""
    assert name in err and len(err.strip().splitlines()) == 1


def test_bullet_flags_are_refused_by_the_analytic_model(capsys):
    rc = main(["simulate", "--video", "walk.gif"])
    _, err = capsys.readouterr()
    assert rc == 2 and "--video" in err


@pytest.mark.parametrize("flags,name", [(("--video-fps", "0"), "--video-fps"),
                                        (("--video-fps", "-1"), "--video-fps"),
                                        (("--video-size", "0", "0"), "--video-size"),
                                        (("--video", "walk.avi"), "--video"),
                                        (("--belt-speed", "fast"), "--belt-speed"),
                                        (("--launches", "0"), "--launches")])
def test_bad_bullet_flags_refused_by_the_parser_in_one_line(capsys, flags, name):
    rc, out, err = simulate(capsys, *flags)
    assert rc == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and name in lines[0]


def test_bad_pin_height(capsys):
    rc, _, err = simulate(capsys, "--toe-height", "0.5")
    assert rc == 2 and "toe-height" in err and "travel" in err


def test_gif_has_the_frame_delay_of_its_fps(capsys, tmp_path):
    video = tmp_path / "walk.gif"
    rc, out, _ = simulate(capsys, "--steps", "1", "--video", str(video), "--video-fps", "10",
                          "--video-size", "48", "32")
    assert rc == 0
    with Image.open(video) as im:
        assert im.n_frames > 3
        assert im.size == (96, 32)  # side and front views side by side
        delays = []
        for k in range(im.n_frames):
            im.seek(k)
            delays.append(im.info["duration"])
    assert set(delays) == {100}  # ms: 10 frames per simulated second, played in real time


def test_launches_json(capsys):
    rc, out, _ = simulate(capsys, "--launches", "2", "--steps", "2", "--json")
    assert rc == 0
    doc = json.loads(out)
    for name in ("pins", "retracted"):
        walks = doc[name]["walks"]
        assert len(walks) == 2
        assert all(set(w) == {"steps", "end", "final_yaw_deg"} and 0 <= w["steps"] <= 2
                   for w in walks)
        assert all(isinstance(w["final_yaw_deg"], float) and abs(w["final_yaw_deg"]) < 90
                   for w in walks)
        assert all(w["end"] == "step_limit" for w in walks if w["steps"] == 2)
        assert doc[name]["median_steps"] == sorted(w["steps"] for w in walks)[0] / 2 + sorted(
            w["steps"] for w in walks)[1] / 2
    assert doc["settings"]["seed"] == 0 and doc["settings"]["launches"] == 2


def test_launches_and_video_do_not_go_together(capsys, tmp_path):
    rc, _, err = simulate(capsys, "--launches", "2", "--video", str(tmp_path / "w.gif"))
    assert rc == 2 and "--launches" in err


@pytest.mark.parametrize("stage", ["fsync", "replace"])
def test_a_video_on_a_full_disk_keeps_the_old_one_and_says_so(stage, capsys, tmp_path,
                                                              full_disk):
    """Issue 27: --video is written atomically; a write failing with ENOSPC leaves the
    previous video whole and no temporary file, and is one line naming --video, the file
    and the full disk (it was a traceback)."""
    video = tmp_path / "walk.gif"
    flags = ("--steps", "1", "--video", str(video), "--video-size", "24", "16")
    assert simulate(capsys, *flags)[0] == 0
    before = video.read_bytes()
    full_disk(stage)
    rc, _, err = simulate(capsys, *flags)
    assert rc == 2
    assert err == f"error: --video {video}: could not write it (the disk is full)\n"
    assert video.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["walk.gif"]
