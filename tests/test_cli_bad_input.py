"""Bad input to the ``toe-walker`` commands simulate, gait and analyze (and the top-level
parser): every flag that takes a value is given bad values; each must stop the command
with a non-zero exit, one line on stderr, no traceback, within seconds. And their help:
every flag says its default, and its unit where it takes a quantity."""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from toe_env.cli import build_parser, main

# {subcommand: {flag: [bad values, each a list of argv words]}}. Paths are filled in by
# the fixture: DIR is an existing directory, FILE an existing file.
BAD = {
    "simulate": {
        "--model": [["quantum"]],
        "--slope-deg": [["abc"], ["nan"], ["45"]],
        "--slope-rad": [["0.6"], ["inf"], ["-0.5"]],
        "--toe-height": [["-0.1"], ["x"], ["0.5"]],
        "--arch-height": [["-1"], ["2"], ["inf"]],
        "--param": [["k=abc"], ["zz=1"], ["l=-1"], ["k"], ["g=nan"]],
        "--steps": [["1.5"], ["x"], ["-3"]],
        "--state": [["nan", "0", "0", "0", "0", "0"], ["0", "0", "0"], ["2", "0", "0", "0", "0", "0"]],
        "--plot": [["/nonexistent-dir/x.png"], ["x.xyz"], ["DIR"], ["FILE/x.png"],
                   ["DIR/" + "p" * 300 + ".png"]],
        "--seed": [["-1"], ["x"]],
        "--dynamics": [["printed"]],
    },
    "gait": {
        "--slope-deg": [["abc"], ["60"]],
        "--slope-rad": [["1"], ["nan"]],
        "--toe-height": [["-1"], ["0.5"]],
        "--arch-height": [["x"], ["-0.01"]],
        "--param": [["g=0"], ["w"]],
        "--guess": [["nan", "0", "0", "0", "0", "0"], ["1", "2"]],
        "--starts": [["-1"], ["x"], ["0"]],
        "--seed": [["-2"], ["1.5"]],
    },
    "analyze": {
        "--walker": [["x"]],
        "--slopes": [["0.6"], ["a:b:c"], ["0.1:0.2:0"], ["0.01,nan"]],
        "--toe-heights": [["-1"], ["x"]],
        "--arch-heights": [["x"], ["nan"]],
        "--k": [["7"], ["inf"], ["-0.1"]],
        "--basin-sizes": [["0.1,0.01"], ["-1"], ["x"]],
        "--basin-trials": [["-1"], ["x"]],
        "--basin-steps": [["0"], ["2.5"]],
        "--seed": [["-1"]],
        "--lqr-trials": [["0"]],
        "--starts": [["-1"], ["2.5"]],
        "--out": [["FILE"], ["FILE/sub"], ["DIR/" + "d" * 300]],
        "--workers": [["0"], ["x"]],
        "--ray": [[""]],
    },
}
# Given with each case, so that the value under test is the only bad one (gait needs a slope).
REQUIRED = {"gait": ["--planar", "--slope-rad", "0.009"], "simulate": [], "analyze": []}
SLOPE_FLAGS = ("--slope-deg", "--slope-rad")
# argv that are bad as a whole.
BAD_ARGV = [[], ["nosuch"], ["--bogus"], ["simulate", "--bogus"], ["gait", "--planar"],
            ["analyze", "--walker", "none"]]
# Flags that toe_env.bullet.cli adds to simulate (checked by its own tests).
BULLET_GROUP = "PyBullet walker"


def _cases():
    for command, flags in BAD.items():
        for flag, values in flags.items():
            for value in values:
                text = "_".join(value)
                yield pytest.param(command, flag, value,
                                   id=f"{command}{flag}={text if len(text) < 60 else 'too-long'}")


def _actions(command: str) -> list[argparse.Action]:
    """The flags of ``command`` its help lists (without --help and the PyBullet-only
    group; a renamed flag, kept only to be refused, is not listed: see
    :func:`test_a_renamed_flag_is_refused_naming_its_new_name`)."""
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    parser = sub.choices[command]
    bullet = {a.dest for g in parser._action_groups if g.title == BULLET_GROUP
              for a in g._group_actions}
    return [a for a in parser._actions
            if a.option_strings and a.dest not in bullet and a.dest != "help"
            and a.help != argparse.SUPPRESS]


def _value_flags(command: str) -> set[str]:
    """Flags of ``command`` that take a value (not store_true)."""
    return {a.option_strings[-1] for a in _actions(command) if a.nargs != 0}


@pytest.mark.parametrize("command", sorted(BAD))
def test_every_flag_has_help_with_its_default_and_unit(command):
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert sub.choices[command].description
    for a in _actions(command):
        text = a.help or ""
        assert "default" in text, (command, a.option_strings)
        quantity = a.nargs != 0 and not a.choices and getattr(a.type, "__name__", "") not in (
            "file", "output_dir")
        if quantity:
            assert "[" in text or "integer" in text, (command, a.option_strings, text)


def test_top_level_flags_have_help():
    for a in build_parser()._actions:
        assert a.help, a.option_strings


@pytest.mark.parametrize("command", sorted(BAD))
def test_every_flag_that_takes_a_value_has_bad_cases(command):
    assert _value_flags(command) == set(BAD[command])


def _run(argv, capsys) -> tuple[int, str, str, float]:
    t = time.perf_counter()
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    elapsed = time.perf_counter() - t
    cap = capsys.readouterr()
    return code, cap.out, cap.err, elapsed


def _assert_one_line_error(code, err, elapsed, argv):
    assert code != 0, argv
    assert err.strip() and err.strip().count("\n") == 0, f"{argv}: stderr is\n{err}"
    assert "Traceback" not in err
    assert "error" in err
    assert elapsed < 10, f"{argv} took {elapsed:.1f} s"


@pytest.fixture
def paths(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # nothing a failing case might write lands in the repo
    (tmp_path / "a_file").write_text("x")
    return {"DIR": str(tmp_path), "FILE": str(tmp_path / "a_file")}


@pytest.mark.parametrize("command,flag,value", list(_cases()))
def test_bad_value_is_one_line_on_stderr(command, flag, value, paths, capsys):
    for key, path in paths.items():
        value = [v.replace(key, path) for v in value]
    required = REQUIRED[command] if flag not in SLOPE_FLAGS else ["--planar"]
    argv = [command, *required, flag, *value]
    code, out, err, elapsed = _run(argv, capsys)
    _assert_one_line_error(code, err, elapsed, argv)
    assert not (Path(paths["DIR"]) / "runs").exists()  # stopped before any work


@pytest.mark.parametrize("argv", BAD_ARGV, ids=lambda a: " ".join(a) or "nothing")
def test_bad_command_line_is_one_line_on_stderr(argv, paths, capsys):
    code, out, err, elapsed = _run(argv, capsys)
    _assert_one_line_error(code, err, elapsed, argv)


@pytest.mark.parametrize("argv", [["analyze", "--model", "3d"], ["analyze", "--model"],
                                  ["analyze", "--walker", "3d", "--model", "planar"]],
                         ids=lambda a: " ".join(a))
def test_a_renamed_flag_is_refused_naming_its_new_name(argv, paths, capsys):
    """analyze's --model (which walker) is --walker, since --model names the simulator on
    simulate: the old name stops the command, before any work, with the new one."""
    code, out, err, elapsed = _run(argv, capsys)
    _assert_one_line_error(code, err, elapsed, argv)
    assert "argument --model: renamed, use --walker (planar, 3d, both, none)" in err, err
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert "--model" not in sub.choices["analyze"].format_help()
    assert not (Path(paths["DIR"]) / "runs").exists()


@pytest.mark.parametrize("argv", [["simulate", "--steps", "-1"],
                                  ["analyze", "--out", "/dev/null/x"]])
def test_bad_input_in_a_real_process_prints_no_traceback(argv):
    out = subprocess.run([sys.executable, "-m", "toe_env.cli", *argv], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr, out.stderr


def test_steps_is_not_materialised_before_the_walk():
    """A walk asked for 1e9 steps that falls in its 2nd costs 2 steps, in time and memory:
    run under an address-space limit far below the 8 GB a list of 1e9 items needs."""
    import resource

    limit = 3 * 1024**3

    def cap():
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    out = subprocess.run([sys.executable, "-m", "toe_env.cli", "simulate", "--steps", "1000000000",
                          "--json"], capture_output=True, text=True, timeout=600, preexec_fn=cap,
                         env={**os.environ, "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"})
    assert out.returncode == 0, out.stderr[-2000:]
    doc = json.loads(out.stdout)
    assert doc["fell"] and doc["steps_completed"] == 1


def test_heights_print_without_float_noise(capsys):
    assert main(["simulate"]) == 0
    head = capsys.readouterr().out.splitlines()[0]
    assert head == "derived dynamics, slope 1.500 deg, toe 8.9395 mm, arch none", head


def _no_nan(text: str):
    def refuse(name):
        raise AssertionError(f"bare {name} in JSON")
    return json.loads(text, parse_constant=refuse)


def test_analyze_json_files_have_no_bare_nan_and_json_prints_one_document(tmp_path, capsys):
    """A grid with a point where no gait exists (NaN fields) and one with a gait, and no
    basin estimate: the paper's 3D walker at 1.5 deg without a toe (none) and with its toe."""
    argv = ["analyze", "--walker", "3d", "--slopes", "0.02618", "--toe-heights", "none,0.00894",
            "--arch-heights", "none", "--basin-trials", "0", "--no-plots", "--no-progress",
            "--out", str(tmp_path), "--json"]
    assert main(argv) == 0
    doc = _no_nan(capsys.readouterr().out)  # the whole of stdout is one document
    grid = doc["grids"]["3d_k0.5"]
    data = _no_nan(Path(grid["json"]).read_text())
    rows = data["rows"]
    assert len(rows) == 2 and not all(r["found"] for r in rows)
    missing = [r for r in rows if not r["found"]][0]
    assert missing["max_multiplier"] is None and missing["basin"] is None
    found = [r for r in rows if r["found"]][0]
    assert math.isfinite(found["max_multiplier"])
    assert grid["summary"] == data["summary"]
    assert doc["lqr"] is None


@pytest.mark.parametrize("model", ["analytic", "bullet"])
def test_simulate_zero_steps_means_zero(model, capsys):
    """--steps 0 simulates no step (it once meant 20 on the PyBullet walker)."""
    assert main(["simulate", "--model", model, "--steps", "0", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    steps = doc["steps_completed"] if model == "analytic" else doc["steps"]
    assert steps == 0, doc
