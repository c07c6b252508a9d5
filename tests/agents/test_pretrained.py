"""The trained agents shipped in agents/pretrained/: each loads with ``--policy
pretrained:NAME`` and walks the held-out episodes of its report exactly as the report
says."""

import csv
import dataclasses
import json
import zipfile
from pathlib import Path

import pytest

from agents import conditions as C
from agents import evaluate as E
from agents.policies import registry as R
from agents.policies.base import PolicyError
from agents.policies.fixed import heights_file_spec
from agents.policies.registry import PRETRAINED_DIR, load_policy, pretrained_agents
from agents.rundir import BASE_FILE, read_run_config

ROOT = Path(__file__).resolve().parents[2]
#: shipped agent (id, NAME) -> (its report folder, the report's policy name of that run,
#: the name it loads with)
SHIPPED = {("ToeWalkerToeOnly-v1", "ppo"): ("ToeWalkerToeOnly-v1-quick",
                                            "PPO seed 2 (150528 steps)", "PPO pretrained"),
           ("ToeWalkerToeOnly-v1", "ars"): ("ToeWalkerToeOnly-v1-quick",
                                            "ARS seed 0 (150215 steps)", "ARS pretrained"),
           ("ToeWalker-v1", "ppo"): ("ToeWalker-v1-quick", "PPO seed 1 (150528 steps)",
                                     "PPO pretrained"),
           ("ToeWalker-v1", "ars"): ("ToeWalker-v1-quick", "ARS seed 2 (150233 steps)",
                                     "ARS pretrained"),
           ("ToeWalkerRobust-v1", "ppo"): ("ToeWalkerRobust-v1-quick",
                                           "PPO seed 2 (150528 steps)", "PPO pretrained"),
           ("ToeWalkerPlanar-v1", "ppo"): ("ToeWalkerPlanar-v1-quick",
                                           "PPO seed 1 (151552 steps)", "PPO pretrained"),
           ("ToeWalkerPlanar-v1", "ppo-residual"): (
               "ToeWalkerPlanar-v1-quick", "PPO residual seed 2 (151552 steps)",
               "PPO residual pretrained on hand-tuned per slope"),
           # (trained on ToeWalkerPlanar-v1, scored on its course: the --course report)
           ("ToeWalkerPlanarCourse-v1", "ppo"): ("ToeWalkerPlanarCourse-v1-quick",
                                                 "PPO seed 1 (151552 steps)", "PPO pretrained"),
           ("ToeWalkerPlanarCourse-v1", "ppo-residual"): (
               "ToeWalkerPlanarCourse-v1-quick", "PPO residual seed 0 (151552 steps)",
               "PPO residual pretrained on hand-tuned per slope"),
           ("TreadmillWalker-v1", "ppo"): ("TreadmillWalker-v1-quick",
                                           "PPO seed 0 (3072 steps)", "PPO pretrained"),
           ("TreadmillWalker-v1", "ppo-residual"): (
               "TreadmillWalker-v1-quick", "PPO residual seed 2 (3072 steps)",
               "PPO residual pretrained on tuned pins")}
#: the first held-out episodes of the first slope bin (the PyBullet walker's are slower)
N_EPISODES = {"TreadmillWalker-v1": 2}
N_EPISODES_ANALYTIC = 3


def test_the_shipped_agents_are_the_ones_the_readme_lists():
    assert pretrained_agents() == sorted(SHIPPED)
    readme = (PRETRAINED_DIR / "README.md").read_text()
    for (env_id, algo), (report, _, _) in SHIPPED.items():
        assert f"`{env_id}`, `pretrained:{algo}`" in readme and report in readme
        cfg = (PRETRAINED_DIR / env_id / algo / "config.yml").read_text()
        assert "/work" not in cfg and "/tmp" not in cfg  # no machine path shipped


@pytest.mark.parametrize("env_id, algo", sorted(SHIPPED))
def test_a_shipped_agent_walks_its_reports_episodes(env_id, algo):
    report, name, loaded_name = SHIPPED[(env_id, algo)]
    with open(ROOT / "docs/compare" / report / "episodes.csv") as f:
        rows = [r for r in csv.DictReader(f) if r["policy"] == name]
    assert rows, f"no rows of {name!r} in {report}/episodes.csv"
    n = N_EPISODES.get(env_id, N_EPISODES_ANALYTIC)
    cset = C.evaluation_set(env_id, n_per_bin=n)
    pol = load_policy(f"pretrained:{algo}", env_id)
    assert pol.name == loaded_name
    eps = E.run_policy(env_id, pol, dataclasses.replace(cset, conditions=cset.conditions[:n]))
    assert len(eps) == n
    want = {int(r["seed"]): int(r["steps"]) for r in rows}
    assert [e.steps for e in eps] == [want[e.seed] for e in eps]


def test_an_unknown_pretrained_agent_names_the_shipped_ones_id_by_id(tmp_path, monkeypatch):
    shipped = ("shipped: ToeWalker-v1: pretrained:ars, pretrained:ppo; ToeWalkerPlanar-v1: "
               "pretrained:ppo, pretrained:ppo-residual; ToeWalkerPlanarCourse-v1: "
               "pretrained:ppo, pretrained:ppo-residual; ToeWalkerRobust-v1: pretrained:ppo; "
               "ToeWalkerToeOnly-v1: pretrained:ars, pretrained:ppo; "
               "TreadmillWalker-v1: pretrained:ppo, pretrained:ppo-residual")
    with pytest.raises(PolicyError) as exc:
        load_policy("pretrained:sac", "ToeWalker-v1")
    assert str(exc.value) == f"no pretrained agent 'sac' for ToeWalker-v1; {shipped}"
    with pytest.raises(PolicyError, match="no pretrained agent 'ppo-residual' for "
                                          "ToeWalker-v1; shipped: ToeWalker-v1: pretrained:ars, "
                                          "pretrained:ppo;"):
        load_policy("pretrained:ppo-residual", "ToeWalker-v1")
    with pytest.raises(PolicyError, match="no pretrained agent 'ars' for ToeWalkerRobust-v1"):
        load_policy("pretrained:ars", "ToeWalkerRobust-v1")
    # every id has an agent now: an id without one, and none at all, in a folder of
    # ToeWalker-v1's PPO alone (the course id's agent is not another id's, nor is one found
    # where none is shipped)
    (tmp_path / "ToeWalker-v1").mkdir()
    (tmp_path / "ToeWalker-v1" / "ppo").symlink_to(PRETRAINED_DIR / "ToeWalker-v1" / "ppo")
    monkeypatch.setattr(R, "PRETRAINED_DIR", tmp_path)
    with pytest.raises(PolicyError) as exc:
        load_policy("pretrained:ppo", "ToeWalkerPlanarCourse-v1")
    assert str(exc.value) == ("no pretrained agent 'ppo' for ToeWalkerPlanarCourse-v1; "
                              "shipped: ToeWalker-v1: pretrained:ppo")
    monkeypatch.setattr(R, "PRETRAINED_DIR", tmp_path / "ToeWalker-v1" / "none")
    with pytest.raises(PolicyError) as exc:
        load_policy("pretrained:ppo", "ToeWalker-v1")
    assert str(exc.value) == "no pretrained agent 'ppo' for ToeWalker-v1; shipped: none"


def test_a_shipped_agent_carries_what_loading_it_needs():
    """A run trained with normalised observations ships its statistics; a residual run on a
    heights file ships that file; no shipped file names a machine path."""
    for env_id, algo in SHIPPED:
        run = PRETRAINED_DIR / env_id / algo
        cfg = read_run_config(run)   # (checks config.yml.sha256 where there is one)
        assert (run / "vecnormalize.pkl").is_file() == bool(cfg["normalize"]), run
        residual = cfg["residual"]
        assert (residual is not None) == algo.endswith("-residual"), run
        if residual is not None and heights_file_spec(residual["base"]):
            assert (run / BASE_FILE).is_file(), run
        with zipfile.ZipFile(run / "model.zip") as z:
            assert b"/work" not in z.read("data") and b"/tmp" not in z.read("data"), run


def test_a_course_ids_agents_are_runs_of_the_id_it_is_the_course_of():
    """ToeWalkerPlanarCourse-v1's agents were trained on ToeWalkerPlanar-v1 and load on the
    course (the walk test above); a run of another id does not."""
    for algo in ("ppo", "ppo-residual"):
        cfg = read_run_config(PRETRAINED_DIR / "ToeWalkerPlanarCourse-v1" / algo)
        assert cfg["env_id"] == "ToeWalkerPlanar-v1"
    with pytest.raises(PolicyError, match="trained on ToeWalker-v1, not "
                                          "ToeWalkerPlanarCourse-v1"):
        load_policy(str(PRETRAINED_DIR / "ToeWalker-v1" / "ppo"), "ToeWalkerPlanarCourse-v1")


def test_the_evaluate_command_takes_a_pretrained_agent(tmp_path, capsys):
    from toe_env.cli import main

    assert main(["evaluate", "--env", "ToeWalker-v1", "--policy", "pretrained:ppo", "--n-per-bin",
          "1", "--out", str(tmp_path / "ev"), "--json", "--no-progress"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["policies"][0]["name"] == "PPO pretrained"
