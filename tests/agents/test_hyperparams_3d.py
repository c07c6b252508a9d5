"""The 3D ids' entries of every algorithm's YAML agree on what the 3D task needs: no
VecNormalize (the deviation observation is already scaled, and the falling step's
deviation would swamp the running variance), narrow exploration where the algorithm has
a log_std_init, and no env kwargs: the id's own task (decision point and disturbances
included) is what every algorithm trains on."""

import pytest

from agents.rundir import ALGO_NAMES
from agents.train import load_hyperparams, parse_expr

IDS_3D = ("ToeWalker-v1", "ToeWalkerToeOnly-v1")


@pytest.mark.parametrize("env_id", IDS_3D)
@pytest.mark.parametrize("algo", ALGO_NAMES)
def test_3d_entries_do_not_normalise_and_explore_narrowly(algo, env_id):
    hp = load_hyperparams(algo, env_id)
    assert hp.get("normalize", False) is False, f"{algo}.yml[{env_id}] normalises"
    assert not hp.get("env_kwargs"), f"{algo}.yml[{env_id}] changes the id's task"
    kwargs = dict(parse_expr(hp["policy_kwargs"], "policy_kwargs")) \
        if "policy_kwargs" in hp else {}
    if "log_std_init" in kwargs or algo in ("ppo", "sac", "tqc", "crossq"):
        assert kwargs["log_std_init"] == -2.0, f"{algo}.yml[{env_id}]"
