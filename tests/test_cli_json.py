"""One vocabulary across ``toe-walker``'s commands: every command that reports figures
takes ``--json`` and then prints one JSON document on stdout (everything else goes to
stderr), and ``toe-walker --help`` lists the tools that run as ``python -m`` instead of
as subcommands."""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import pytest

from toe_env import cli
from toe_env.cli import build_parser, main

REPO = Path(__file__).resolve().parents[1]
ENV = "ToeWalkerPlanar-v1"
AGENTS = ["--env", ENV, "--runs-root", "runs", "--no-progress"]
#: The commands that report no figures, so take no --json: ``docs`` rewrites pages.
NO_FIGURES = {"docs"}
#: Cheap valid arguments of each command whose --json output is parsed below (``compare
#: --json``: tests/agents/test_agents.py, test_compare_tiny).
CHEAP: dict[str, list[str]] = {
    "simulate": ["--steps", "1"],
    "gait": ["--planar", "--slope-rad", "0.009"],
    "analyze": ["--walker", "planar", "--slopes", "0.009", "--toe-heights", "none",
                "--starts", "4", "--basin-trials", "0", "--no-plots", "--no-progress",
                "--out", "analysis"],
    "train": ["--n-timesteps", "64", "--n-envs", "1", *AGENTS],
    "tune-heights": ["--n-coarse", "1", "--n-fine", "1", "--n-per-bin", "1", *AGENTS],
    "evaluate": ["--policy", "none", "--n-per-bin", "1", *AGENTS],
}


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def test_every_command_that_reports_figures_takes_json():
    subs = _subcommands()
    assert NO_FIGURES < set(subs)
    assert set(CHEAP) | {"compare"} == set(subs) - NO_FIGURES   # each one is run below
    missing = [name for name, p in subs.items()
               if name not in NO_FIGURES and "--json" not in p._option_string_actions]
    assert not missing, f"no --json: {missing}"


def _strict_json(text: str):
    """json.loads of exactly one document, refusing NaN and Infinity (not JSON)."""
    def refuse(name):
        raise ValueError(f"bare {name} in the JSON output")

    return json.loads(text, parse_constant=refuse)


@pytest.mark.parametrize("command", sorted(CHEAP))
def test_json_prints_one_document_on_stdout(command, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main([command, *CHEAP[command], "--json"]) == 0
    doc = _strict_json(capsys.readouterr().out)
    assert isinstance(doc, dict) and doc


def test_train_and_tune_heights_json_name_what_they_wrote(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["train", *CHEAP["train"], "--json"]) == 0
    doc = _strict_json(capsys.readouterr().out)
    assert Path(doc["run_dir"], "model.zip").exists() and doc["num_timesteps"] >= 64
    assert 0 < doc["train_seconds"] <= doc["seconds"] + 0.05
    assert main(["tune-heights", *CHEAP["tune-heights"], "--json"]) == 0
    doc = _strict_json(capsys.readouterr().out)
    assert json.loads(Path(doc.pop("out")).read_text()) == doc


def _python_m_modules() -> set[str]:
    """The agents modules that run as ``python -m`` (an ``if __name__ == "__main__"``
    block) and are not a command module of ``toe-walker``."""
    found = set()
    for path in (REPO / "agents").rglob("*.py"):
        if 'if __name__ == "__main__":' in path.read_text():
            found.add(".".join(path.relative_to(REPO).with_suffix("").parts))
    return found - set(cli._COMMAND_MODULES)


def test_help_lists_every_python_m_tool_with_one_line(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    tools = _python_m_modules()
    assert {"agents.headroom", "agents.bullet_video", "agents.sensing_experiment",
            "agents.hyperparams.zoo_search", "agents.sim_planner"} <= tools
    for module in tools:
        lines = [ln for ln in text.splitlines() if f"python -m {module} " in ln]
        assert len(lines) == 1, (module, lines)
        # the command, then what it does, on that one line
        assert re.fullmatch(rf"  python -m {re.escape(module)} +\S.*\S", lines[0]), lines[0]
