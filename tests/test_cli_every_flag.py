"""Every subcommand of ``toe-walker``, with bad values of each of its flags that take a
value, ends at once with a clear error: a non-zero exit, one line on stderr, no traceback,
in a real process. (tests/test_cli_bad_input.py holds hand-picked bad values of simulate,
gait and analyze, run in-process, and their help; this file sweeps every subcommand.)

The subcommands and their flags are read from the parser (``toe_env.cli.build_parser``),
so a new subcommand or flag is covered without editing this file: :func:`_bad_values`
picks bad values by the flag's kind (a choice, a whole or real number, a list, a path
written or read, a special flag), and a flag of a kind it cannot tell gets ``nan`` and
``-1``.

Each case runs ``python -m toe_env.cli COMMAND BASE... --flag BAD`` in a subprocess, in a
fresh folder (anything a case writes stays there). ``BASE`` are cheap valid arguments of
the command (tiny budgets, the planar env), so that a bad value that slips through shows
as a run that does work (and usually as a timeout), not as a long real job.

What "one line" counts: argparse's usage block (the ``usage:`` line and its continuation
lines, printed before an argparse error) is not counted; besides it, stderr must hold
exactly one non-empty line, and that line must name the flag or the bad value.

"At once": each case must end within :data:`CASE_SECONDS` of wall time, with
:data:`WORKERS` cases running together on this 2-core machine (a case alone takes
1.5-6 s, mostly Python imports).
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from toe_env.cli import build_parser

pytestmark = pytest.mark.slow   # about 90 cases, about a minute in all

REPO = Path(__file__).resolve().parents[1]
ENV = "ToeWalkerPlanar-v1"
CASE_SECONDS = 30.0
WORKERS = 4

AGENTS = ["--runs-root", "runs", "--no-progress"]
#: Cheap valid arguments per subcommand (a new subcommand runs with none).
BASE: dict[str, list[str]] = {
    "simulate": ["--steps", "1"],
    "gait": [],
    "analyze": ["--walker", "none", "--no-plots", "--no-progress", "--out", "analysis"],
    "train": ["--env", ENV, "--n-timesteps", "64", "--n-envs", "1", *AGENTS],
    "tune-heights": ["--env", ENV, "--n-coarse", "1", "--n-fine", "1", "--n-per-bin", "1",
                     *AGENTS],
    "evaluate": ["--env", ENV, "--policy", "none", "--n-per-bin", "1", *AGENTS],
    "compare": ["--env", ENV, "--budget", "tiny", *AGENTS],
}

#: Arguments a flag's argument group needs to be used at all: simulate refuses the PyBullet
#: walker's flags for the analytic model, which would hide whether their values are checked.
GROUP_BASE: dict[str, list[str]] = {"PyBullet walker": ["--model", "bullet"]}

# Placeholders, replaced in each case's folder: an existing file, a path under that file
# (a file where a folder should be), a path that does not exist.
FILE, UNDER_FILE, MISSING = "{FILE}", "{FILE}/sub", "{MISSING}"

#: Flags that take paths: written (a file where a folder should be is bad) or read (a
#: missing file, and a file of the wrong kind, are bad).
OUTPUT_PATHS = {"out", "runs_root", "run_dir", "plot", "video"}
INPUT_PATHS = {"resume", "conf_file"}
#: Flags of their own kind, with values that are bad for them.
SPECIAL = {
    "param": [["nosuch=1"], ["k=abc"], ["k=nan"], ["k=-1"]],
    "policy": [["no-such-policy"], [FILE]],
    # a speed in [-5, 5] m/s (negative: the belt runs backwards) or 'match'
    "belt_speed": [["nan"], ["9"], ["fast"]],
}
#: Whole numbers: negative (a count, a seed); the syntax ("abc", "1.5") is argparse's own
#: int check, the same for every flag. Real numbers: not finite, and far out of range.
INTEGERS = [["-1"]]
REALS = [["nan"], ["-1e9"]]
LISTS = [["abc"], ["nan"]]
#: A flag of a kind not told apart above (a custom argparse action, a string): values bad
#: for any number or count. If one of them is valid for it, give it its own in SPECIAL.
UNKNOWN = [["nan"], ["-1"]]


def _returns(kind, parse) -> bool:
    for probe in ("1", "0.01", "0.5", "ppo", "0.01,0.02"):
        try:
            value = parse(probe)
        except (argparse.ArgumentTypeError, ValueError, TypeError):
            continue
        if isinstance(value, kind) and not isinstance(value, bool):
            return True
    return False


def _bad_values(action: argparse.Action) -> list[list[str]]:
    """Bad values for one flag, each a list of argv tokens after it."""
    dest = action.dest
    if dest in SPECIAL:
        return SPECIAL[dest]
    if dest in OUTPUT_PATHS:
        suffix = Path(str(action.metavar or "")).suffix
        return [[UNDER_FILE + suffix]]
    if dest in INPUT_PATHS:
        return [[MISSING], [FILE]]
    if action.choices is not None:
        return [["no-such-choice"]]
    parse = action.type
    if isinstance(action.nargs, int) and action.nargs > 1:
        bad = INTEGERS if parse is int else REALS
        return [v * action.nargs for v in bad]
    if parse is int or (parse not in (None, float) and _returns(int, parse)):
        return INTEGERS
    if parse is float or (parse is not None and _returns(float, parse)):
        return REALS
    if parse is not None and _returns(list, parse):
        return LISTS
    return UNKNOWN


def _cases() -> list[tuple[str, str, list[str]]]:
    """(command, flag, bad values); the flag is its longest spelling, preceded by what
    its group needs (:data:`GROUP_BASE`), e.g. ``"--model bullet --video-fps"``."""
    sub = next(a for a in build_parser()._actions
               if isinstance(a, argparse._SubParsersAction))
    cases = []
    for command, parser in sub.choices.items():
        group_of = {id(a): g.title for g in parser._action_groups for a in g._group_actions}
        for action in parser._actions:
            if not action.option_strings or action.nargs == 0:
                continue    # positionals (none so far), -h and on/off switches
            flag = " ".join([*GROUP_BASE.get(group_of.get(id(action), ""), []),
                             max(action.option_strings, key=len)])
            cases += [(command, flag, values) for values in _bad_values(action)]
    return cases


CASES = _cases()


def _run(case, folder: Path) -> dict:
    command, flag, values = case
    folder.mkdir(parents=True)
    (folder / "a_file").write_text("not a folder, a run dir or a heights file\n")
    values = [v.replace("{FILE}", str(folder / "a_file"))
               .replace("{MISSING}", str(folder / "missing")) for v in values]
    argv = [sys.executable, "-m", "toe_env.cli", command, *BASE.get(command, []),
            *flag.split(), *values]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get(
        "PYTHONPATH", "")]), "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    t = time.monotonic()
    try:
        res = subprocess.run(argv, cwd=folder, env=env, capture_output=True, text=True,
                             timeout=CASE_SECONDS + 30, check=False)
        code, err = res.returncode, res.stderr
    except subprocess.TimeoutExpired as exc:
        code, err = None, (exc.stderr or b"").decode(errors="replace") + "\n[timed out]"
    return {"argv": argv[3:], "values": values, "code": code, "stderr": err,
            "seconds": time.monotonic() - t}


@pytest.fixture(scope="module")
def results(request, tmp_path_factory):
    """The runs of the selected cases (``-k`` picks some), :data:`WORKERS` at a time."""
    selected = [item.callspec.params["case"] for item in request.session.items
                if item.module is request.module and hasattr(item, "callspec")
                and "case" in item.callspec.params]
    root = tmp_path_factory.mktemp("bad_input")
    with ThreadPoolExecutor(WORKERS) as pool:
        futures = {_id(c): pool.submit(_run, c, root / f"case{i}")
                   for i, c in enumerate(selected)}
        return {k: f.result() for k, f in futures.items()}


def _id(case) -> str:
    command, flag, values = case
    return f"{command} {flag} {' '.join(values)}"


def error_lines(stderr: str) -> list[str]:
    """The non-empty lines of ``stderr`` besides argparse's usage block."""
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    if lines and lines[0].startswith("usage:"):
        end = next((i for i, ln in enumerate(lines) if re.match(r"\S.*: error: ", ln)),
                   len(lines))
        lines = lines[end:]
    return lines


def test_error_lines_drops_only_the_usage_block():
    usage = "usage: toe-walker x [-h]\n                    [--y Y]\ntoe-walker x: error: --y\n"
    assert error_lines(usage) == ["toe-walker x: error: --y"]
    assert error_lines("warning\ntoe-walker x: error: --y\n") == [
        "warning", "toe-walker x: error: --y"]


def test_every_subcommand_is_covered():
    commands = {c for c, _, _ in CASES}
    assert {"simulate", "gait", "analyze", "train", "tune-heights", "evaluate",
            "compare"} <= commands


@pytest.mark.parametrize("case", CASES, ids=_id)
def test_bad_value_is_one_clear_line(case, results):
    r = results[_id(case)]
    shown = f"toe-walker {' '.join(r['argv'])}\n--- stderr ---\n{r['stderr']}"
    assert r["code"] not in (0, None), f"exit {r['code']}\n{shown}"
    assert "Traceback" not in r["stderr"], shown
    lines = error_lines(r["stderr"])
    assert len(lines) == 1, shown
    flag = case[1].split()[-1]
    assert flag in lines[0] or any(v and v in lines[0] for v in r["values"]), shown
    assert r["seconds"] < CASE_SECONDS, f"{r['seconds']:.1f} s\n{shown}"
