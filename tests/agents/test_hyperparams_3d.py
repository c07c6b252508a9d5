"""The 3D ids' entries of every algorithm's YAML agree on what the 3D task needs: no
VecNormalize (the deviation observation is already scaled, and the falling step's
deviation would swamp the running variance), narrow exploration where the algorithm has
a log_std_init, and the held-out set's disturbances (an entry may add the decision point)."""

import pytest

from agents.conditions import DISTURBANCES
from agents.rundir import ALGO_NAMES
from agents.train import load_hyperparams, parse_expr

IDS_3D = ("ToeWalker-v0", "ToeWalkerToeOnly-v0")


@pytest.mark.parametrize("env_id", IDS_3D)
@pytest.mark.parametrize("algo", ALGO_NAMES)
def test_3d_entries_do_not_normalise_and_explore_narrowly(algo, env_id):
    hp = load_hyperparams(algo, env_id)
    assert hp.get("normalize", False) is False, f"{algo}.yml[{env_id}] normalises"
    kwargs = dict(hp["env_kwargs"])
    assert kwargs.pop("decision", "strike") in ("strike", "mid_stance"), f"{algo}.yml[{env_id}]"
    assert kwargs == DISTURBANCES[env_id]
    kwargs = dict(parse_expr(hp["policy_kwargs"], "policy_kwargs")) \
        if "policy_kwargs" in hp else {}
    if "log_std_init" in kwargs or algo in ("ppo", "sac", "tqc", "crossq"):
        assert kwargs["log_std_init"] == -2.0, f"{algo}.yml[{env_id}]"
