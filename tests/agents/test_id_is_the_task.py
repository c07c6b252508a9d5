"""The registered id is the task: ``toe-walker evaluate --json`` records each episode's
seed, reset options and steps and the ``gym.make`` keyword arguments it used (none beyond
the id's own), and a plain loop over ``gym.make(ID)`` with the paper toe's action walks the
same steps, episode for episode."""

from __future__ import annotations

import json

import gymnasium as gym
import pytest

import toe_env
from toe_env.analytic import PAPER_TOE_HEIGHT
from toe_env.cli import main


def _plain_steps(env_id: str, seed: int, options: dict) -> int:
    """Steps walked (env steps that did not end in a fall) by the paper's toe, the arch at
    the top of its travel, in a loop a user would write."""
    env = gym.make(env_id)
    try:
        env.reset(seed=seed, options=options)
        interface = env.get_wrapper_attr("interface")
        toe_range, arch_range = interface.height_ranges()
        action = interface.action_for_heights(
            PAPER_TOE_HEIGHT, None if arch_range is None else arch_range[1])
        steps = 0
        while True:
            _, _, terminated, truncated, _ = env.step(action)
            if terminated:
                return steps
            steps += 1
            if truncated:
                return steps
    finally:
        env.close()


@pytest.mark.parametrize("env_id", toe_env.ENV_IDS)
def test_evaluate_json_is_a_plain_loop_over_the_registered_id(env_id, tmp_path, capsys):
    n_per_bin = 1 if env_id in toe_env.BULLET_ENV_IDS else 2
    rc = main(["evaluate", "--env", env_id, "--policy", "paper", "--n-per-bin", str(n_per_bin),
               "--json", "--no-progress", "--out", str(tmp_path / "eval")])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["env_id"] == env_id
    assert doc["make_kwargs"] == {"paper toe": {}}  # nothing beyond the id's own
    episodes = doc["episodes"]
    assert len(episodes) == n_per_bin * len(doc["condition_set"]["bin_edges"][1:])
    seeds = [e["seed"] for e in episodes]
    assert len(set(seeds)) == len(seeds)
    for e in episodes:
        assert e["policy"] == "paper toe"
        assert set(e["reset_options"]) == {"slope"}
        assert e["steps"] == _plain_steps(env_id, e["seed"], e["reset_options"]), e
