"""The simulate CLI pieces, through a small parser with the shared flags."""

import argparse
import io
import json

import pytest

from toe_env.bullet.cli import add_bullet_arguments, run_simulate

pytestmark = pytest.mark.bullet


def parser():
    p = argparse.ArgumentParser()
    # the shared flags, as the project's own CLI defines them
    p.add_argument("--slope-deg", type=float, default=5.5)
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--toe-height", default=None)
    p.add_argument("--arch-height", default=None)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true")
    return add_bullet_arguments(p)


def test_simulate_prints_strikes_and_writes_gif(tmp_path):
    video = tmp_path / "walk.gif"
    args = parser().parse_args(["--steps", "3", "--video", str(video), "--video-fps", "10",
                                "--video-size", "80", "60"])
    out = io.StringIO()
    assert run_simulate(args, out) == 0
    text = out.getvalue()
    assert text.count("stance=") == 3
    assert "walked 3 steps" in text
    assert video.stat().st_size > 1000


def test_simulate_json_and_retracted_pins():
    args = parser().parse_args(["--steps", "5", "--json", "--toe-height", "none",
                                "--arch-height", "none"])
    out = io.StringIO()
    assert run_simulate(args, out) == 0
    recs = [json.loads(line) for line in out.getvalue().splitlines()]
    assert recs[-1]["event"] == "fall" and recs[-1]["fall_reason"]


def test_bad_heights_and_belt_speed(capsys):
    assert run_simulate(parser().parse_args(["--toe-height", "0.5"])) == 2
    assert "travel" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        parser().parse_args(["--belt-speed", "fast"])
