"""The trained agents shipped in agents/pretrained/: each loads with ``--policy
pretrained:ALGO`` and walks the held-out episodes of its report exactly as the report
says."""

import csv
import dataclasses
import json
from pathlib import Path

import pytest

from agents import conditions as C
from agents import evaluate as E
from agents.policies.base import PolicyError
from agents.policies.registry import PRETRAINED_DIR, load_policy, pretrained_agents

ROOT = Path(__file__).resolve().parents[2]
#: shipped agent -> (its report folder, the report's policy name of that run)
SHIPPED = {("ToeWalkerToeOnly-v1", "ppo"): ("ToeWalkerToeOnly-v1-quick",
                                            "PPO seed 2 (150528 steps)"),
           ("ToeWalker-v1", "ppo"): ("ToeWalker-v1-quick", "PPO seed 1 (150528 steps)")}
N_EPISODES = 3  # the first held-out episodes of the first slope bin


def test_the_shipped_agents_are_the_ones_the_readme_lists():
    assert pretrained_agents() == sorted(SHIPPED)
    readme = (PRETRAINED_DIR / "README.md").read_text()
    for (env_id, algo), (report, _) in SHIPPED.items():
        assert f"`{env_id}`, `pretrained:{algo}`" in readme and report in readme
        cfg = (PRETRAINED_DIR / env_id / algo / "config.yml").read_text()
        assert "/work" not in cfg and "/tmp" not in cfg  # no machine path shipped


@pytest.mark.parametrize("env_id, algo", sorted(SHIPPED))
def test_a_shipped_agent_walks_its_reports_episodes(env_id, algo):
    report, name = SHIPPED[(env_id, algo)]
    with open(ROOT / "docs/compare" / report / "episodes.csv") as f:
        rows = [r for r in csv.DictReader(f) if r["policy"] == name]
    assert rows, f"no rows of {name!r} in {report}/episodes.csv"
    cset = C.evaluation_set(env_id, n_per_bin=N_EPISODES)
    pol = load_policy(f"pretrained:{algo}", env_id)
    assert pol.name == f"{algo.upper()} pretrained"
    eps = E.run_policy(env_id, pol, dataclasses.replace(
        cset, conditions=cset.conditions[:N_EPISODES]))
    want = {int(r["seed"]): int(r["steps"]) for r in rows}
    assert [e.steps for e in eps] == [want[e.seed] for e in eps]


def test_an_unknown_pretrained_agent_names_the_shipped_ones():
    with pytest.raises(PolicyError, match="no pretrained agent 'sac' for ToeWalker-v1; "
                                          "shipped: ToeWalker-v1 ppo"):
        load_policy("pretrained:sac", "ToeWalker-v1")
    with pytest.raises(PolicyError, match="no pretrained agent 'ppo' for TreadmillWalker-v1"):
        load_policy("pretrained:ppo", "TreadmillWalker-v1")


def test_the_evaluate_command_takes_a_pretrained_agent(tmp_path, capsys):
    from toe_env.cli import main

    assert main(["evaluate", "--env", "ToeWalker-v1", "--policy", "pretrained:ppo", "--n-per-bin",
          "1", "--out", str(tmp_path / "ev"), "--json", "--no-progress"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["policies"][0]["name"] == "PPO pretrained"
