"""The agents' command line: bad input refused by the parser, help text, where output
goes, what the terminal shows, JSON out."""

from __future__ import annotations

import argparse
import json
import subprocess
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from agents import conditions as C
from agents import evaluate as E
from agents.policies.base import Policy, PolicyError, format_height
from agents.policies.fixed import FixedHeights, default_hand_tuned_path, no_toe_policy, paper_policy
from agents.policies.registry import NAMED_POLICIES, load_policy, register_policy
from toe_env.cli import build_parser, main

ENV = "ToeWalkerPlanar-v1"
AGENT_COMMANDS = ("train", "tune-heights", "evaluate", "compare")


def _strict_json(text: str):
    """json.loads that refuses NaN and Infinity (which are not JSON)."""
    def refuse(name):
        raise ValueError(f"bare {name} in JSON")

    return json.loads(text, parse_constant=refuse)


@pytest.mark.parametrize("argv, flag", [
    (["train", "--seed", "-1"], "--seed"),
    (["compare", "--seed", "-1"], "--seed"),
    (["train", "--seed", str(C.EVAL_SEED_BASE + 7)], "--seed"),
    (["train", "--checkpoint-freq", "0"], "--checkpoint-freq"),
    (["train", "--n-timesteps", "-5"], "--n-timesteps"),
    (["train", "--n-envs", "0"], "--n-envs"),
    (["train", "--n-timesteps", "1e4"], "--n-timesteps"),
    (["tune-heights", "--n-coarse", "0"], "--n-coarse"),
    (["tune-heights", "--n-fine", "0"], "--n-fine"),
    (["tune-heights", "--n-per-bin", "1001"], "--n-per-bin"),
    (["evaluate", "--policy", "none", "--n-per-bin", "0"], "--n-per-bin"),
    (["compare", "--algos", ""], "--algos"),
    (["compare", "--algos", "ppo,dqn"], "--algos"),
    (["compare", "--budget", "huge"], "--budget"),
    (["train", "--algo", "dqn"], "--algo"),
    (["evaluate", "--env", "Nope-v0", "--policy", "none"], "--env"),
])
def test_bad_numbers_and_names_are_refused_by_the_parser(argv, flag, capsys):
    """argparse's usage error (exit 2), naming the flag, before anything runs."""
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    errors = [line for line in err.splitlines() if "error:" in line]
    assert len(errors) == 1 and f"argument {flag}" in errors[0], err


def _agent_parsers() -> dict[str, argparse.ArgumentParser]:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return {name: sub.choices[name] for name in AGENT_COMMANDS}


def test_every_flag_has_help_with_its_default_and_every_command_a_description():
    for name, parser in _agent_parsers().items():
        assert parser.description, name
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            flag = action.option_strings[0]
            assert action.help, f"{name} {flag} has no help"
            assert "default" in action.help or action.required, f"{name} {flag}: no default"


def test_evaluate_help_lists_every_named_policy():
    helps = " ".join(a.help for a in _agent_parsers()["evaluate"]._actions if a.help)
    for name in NAMED_POLICIES:
        assert name in helps, name
    assert "lqr" in NAMED_POLICIES


def test_compare_writes_under_runs_only_and_prints_table_and_verdict(tmp_path, monkeypatch,
                                                                      capsys):
    """The main job on its embedded default (the 3D walker): the output is under runs/
    (ignored by git), never the tracked docs/compare/; the job ends by printing the table
    and the verdict."""
    monkeypatch.chdir(tmp_path)
    assert main(["compare", "--budget", "tiny", "--no-progress"]) == 0
    written = [p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file()]
    assert written and all(p.parts[0] == "runs" for p in written), written
    report = tmp_path / "runs" / "compare" / f"{C.DEFAULT_ENV}-tiny" / "report"
    assert (report / "README.md").exists()
    out = capsys.readouterr().out
    tail = out[out.rindex("| policy |"):]
    assert "| no toe |" in tail and "| PPO (" in tail
    assert "Best agent PPO" in tail and ("Goal" in tail and "met." in tail)
    # and runs/ is what git ignores in this repository
    repo = Path(__file__).resolve().parents[2]
    res = subprocess.run(["git", "check-ignore", "-q", "runs/compare/x/report/README.md"],
                         cwd=repo, capture_output=True, check=False)
    assert res.returncode == 0


def test_json_files_and_json_output_hold_no_nan(tmp_path, capsys):
    cset = C.evaluation_set(ENV, n_per_bin=1)
    eps = E.run_policy(ENV, paper_policy(), cset)
    eps[0].speed = float("nan")          # as for an episode that falls at once
    doc = E.write_results(tmp_path / "ev", eps, cset, [paper_policy().as_dict()])
    assert any(isinstance(v, float) and np.isnan(v) for r in doc["summary"] for v in r.values())
    text = (tmp_path / "ev" / "summary.json").read_text()
    assert _strict_json(text)["summary"][0]["speed"] is None
    assert main(["evaluate", "--env", ENV, "--policy", "none", "--n-per-bin", "1",
                 "--out", str(tmp_path / "ev2"), "--no-progress", "--json"]) == 0
    out = capsys.readouterr().out
    parsed = _strict_json(out)           # exactly one document: nothing before or after
    assert parsed["summary"][0]["policy"] == "no toe"


def test_heights_are_printed_without_float_noise():
    env = gym.make(ENV)
    try:
        env.reset(seed=0)
        with pytest.raises(PolicyError, match=r"toe height 500 mm is outside"):
            FixedHeights(0.5).reset(env)
    finally:
        env.close()
    # (one format_height for the whole project: toe_env.cli_types')
    assert format_height(0.0089395000000001) == "8.9395 mm"
    assert format_height(None) == "none"


def test_named_policies_come_from_one_registry_and_follow_the_protocol(tmp_path):
    from agents.hand_tuning import tune_heights

    tune_heights(ENV, n_coarse=2, n_fine=1, n_per_bin=1, progress=False,
                 out=default_hand_tuned_path(ENV, tmp_path))
    treadmill_only = {"tuned-pins", "sim-planner"}  # (they refuse the analytic ids by name)
    for name in NAMED_POLICIES:
        pol = load_policy(name, "TreadmillWalker-v1" if name in treadmill_only else ENV,
                          runs_root=tmp_path)
        assert isinstance(pol, Policy), name
        assert pol.as_dict()["name"] == pol.name
        assert not hasattr(pol, "env_kwargs")  # (policies do not say how the env is built)
    with pytest.raises(ValueError, match="already registered"):
        register_policy("none", "again")(lambda env_id, root: no_toe_policy())
    with pytest.raises(PolicyError, match="neither one of none, paper"):
        load_policy("nonsense", ENV)
