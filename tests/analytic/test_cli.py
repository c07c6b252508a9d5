"""The ``toe-walker simulate`` and ``gait`` commands."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from toe_env.analytic import PAPER_INITIAL_STATE, PAPER_TOE, AnalyticWalker
from toe_env.cli import main


def test_simulate_default_is_the_papers_experiment(capsys):
    assert main(["simulate", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["initial_state"] == pytest.approx(list(PAPER_INITIAL_STATE))
    assert out["slope_rad"] == pytest.approx(np.radians(1.5))
    assert out["heights"]["toe"] == pytest.approx(PAPER_TOE.toe)
    # the events are the simulator's, with times accumulated over the steps
    walk = AnalyticWalker().walk(PAPER_INITIAL_STATE, PAPER_TOE, 2)
    kinds = [e.kind for s in walk.steps for e in s.events]
    assert [e["kind"] for e in out["events"]] == kinds
    assert out["events"][0]["time"] == pytest.approx(walk.steps[0].events[0].time)
    assert out["steps_completed"] == walk.n_steps


def test_simulate_text_flags_and_plot(tmp_path, capsys):
    png = tmp_path / "walk.png"
    assert main(["simulate", "--toe-height", "none", "--arch-height", "0.01", "--slope-deg", "2",
                 "--steps", "3", "--param", "k=0.45", "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "heel_strike" in text and "toe_contact" not in text
    assert png.stat().st_size > 10_000


def test_simulate_planar_with_state(capsys):
    assert main(["simulate", "--planar", "--slope-rad", "0.009", "--toe-height", "none",
                 "--state", "0.2003", "0.4006", "0", "-0.6255", "-0.0495", "0", "--steps", "5",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["steps_completed"] == 5 and not out["fell"]


@pytest.mark.parametrize("argv,msg", [
    (["simulate", "--toe-height", "-0.1"], "non-negative"),
    (["simulate", "--param", "k=abc"], "expected a number"),
    (["simulate", "--param", "zz=1"], "NAME=VALUE"),
    (["simulate", "--param", "l=-1"], "l = -1.0 m is outside"),
    (["simulate", "--steps", "-1"], "argument --steps: expected an integer >= 0"),
    (["simulate", "--state", "nan", "0", "0", "0", "0", "0"], "expected a finite number"),
    (["gait", "--planar"], "--slope-rad is required"),
])
def test_parser_rejects_bad_flags(argv, msg, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert msg in capsys.readouterr().err


@pytest.mark.parametrize("argv,msg", [
    (["simulate", "--toe-height", "0.5"], "toe height"),
    (["simulate", "--slope-deg", "45"], "slope gamma"),
    (["gait", "--slope-rad", "0.009", "--param", "l_fx=0.1", "--toe-height", "0.1"], "toe height"),
])
def test_model_ranges_give_clear_errors(argv, msg, capsys):
    """Ranges that depend on the walker are the model's to check, before the walk starts."""
    assert main(argv) == 2
    assert msg in capsys.readouterr().err


def test_gait_reports_failure_cleanly(capsys):
    """The 3D walker with the paper's k from its initial state has no gait in reach."""
    code = main(["gait", "--slope-deg", "1.5", "--guess", *map(str, PAPER_INITIAL_STATE), "--json"])
    assert code == 1
    assert json.loads(capsys.readouterr().out)["found"] is False


def test_console_script_runs():
    out = subprocess.run([sys.executable, "-m", "toe_env.cli", "simulate", "--steps", "1"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "heel_strike" in out.stdout


def test_simulate_json_writes_a_nan_as_null(capsys, monkeypatch):
    from toe_env.cli import main

    walk_once = AnalyticWalker.walk

    def walk_with_a_nan(self, *args, **kwargs):
        walk = walk_once(self, *args, **kwargs)
        walk.steps[0].energy_lost = math.nan
        return walk

    monkeypatch.setattr(AnalyticWalker, "walk", walk_with_a_nan)
    assert main(["simulate", "--json", "--steps", "1"]) == 0

    def no_constants(name):
        raise AssertionError(f"{name} is not JSON")

    out = json.loads(capsys.readouterr().out, parse_constant=no_constants)
    assert out["energy_lost_J"] == [None]


def _exit_code(argv: list[str]) -> int:
    """``main(argv)``'s exit code, argparse's own exits (bad flags) included."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


def test_a_plot_where_no_file_can_be_made_is_one_line_naming_it(capsys):
    """Issue 27: ``simulate --plot /proc/x.png`` was a traceback from the atomic write's
    temporary file (for root, /proc passes the folder check: its mode lets root write, yet
    it takes no new file). Now one line naming --plot and the file, exit code 2 (for any
    other user the folder check refuses it, in one line too)."""
    assert _exit_code(["simulate", "--steps", "1", "--plot", "/proc/x.png"]) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "--plot" in lines[0] and "/proc/x.png" in lines[0], err


@pytest.mark.parametrize("stage", ["write", "fsync", "replace"])
def test_a_plot_on_a_full_disk_keeps_the_old_one_and_says_so(stage, tmp_path, full_disk,
                                                              capsys):
    """Issue 27, full disk: the plot's write failing with ENOSPC leaves the previous plot
    whole and no temporary file, and is one line naming --plot, the file and the full
    disk (it was a traceback)."""
    png = tmp_path / "walk.png"
    assert main(["simulate", "--steps", "1", "--plot", str(png)]) == 0
    before = png.read_bytes()
    capsys.readouterr()
    full_disk(stage)
    assert main(["simulate", "--steps", "1", "--plot", str(png)]) == 2
    out, err = capsys.readouterr()
    assert "heel_strike" in out      # the walk itself is printed before the plot is drawn
    assert err.strip() == f"error: --plot {png}: could not write it (the disk is full)"
    assert png.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["walk.png"]
