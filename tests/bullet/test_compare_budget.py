"""The comparison's budget entries for the treadmill walker (agents.compare.ENV_BUDGETS)."""

import pytest

from agents.compare import BUDGETS, ENV_BUDGETS, budget_of
from agents.conditions import evaluation_set
from agents.rundir import ALGO_NAMES


def test_env_budget_entries_override_the_budget_and_keep_the_rest():
    quick = budget_of("quick", "TreadmillWalker-v1")
    over = ENV_BUDGETS["TreadmillWalker-v1"]["quick"]
    assert set(quick) == set(BUDGETS["quick"])
    assert set(quick["timesteps"]) == set(ALGO_NAMES)
    for key, value in over.items():
        if key != "timesteps":
            assert quick[key] == value, key
    for algo in ALGO_NAMES:
        assert quick["timesteps"][algo] == over["timesteps"].get(
            algo, BUDGETS["quick"]["timesteps"][algo]), algo
    # less training than the budget it replaces (the walker is ~30x slower), but the one
    # slope bin (the slope is fixed) keeps at least 20 held-out episodes per policy
    assert quick["timesteps"]["ppo"] < BUDGETS["quick"]["timesteps"]["ppo"]
    held_out = evaluation_set("TreadmillWalker-v1", quick["eval_per_bin"])
    assert held_out.bins == [0] and len(held_out) == quick["eval_per_bin"] >= 20


def test_other_ids_and_no_id_get_the_budget_itself():
    for budget in BUDGETS:
        assert budget_of(budget) == BUDGETS[budget]
        assert budget_of(budget, "ToeWalkerPlanar-v1") == BUDGETS[budget]


def test_env_budget_entries_name_known_budgets_and_keys():
    for env_id, budgets in ENV_BUDGETS.items():
        for budget, over in budgets.items():
            assert budget in BUDGETS, (env_id, budget)
            assert set(over) <= set(BUDGETS[budget]), (env_id, budget)
            assert set(over.get("timesteps", {})) <= set(ALGO_NAMES), (env_id, budget)


def test_unknown_budget_is_refused_by_name():
    with pytest.raises(ValueError, match="'huge'"):
        budget_of("huge", "TreadmillWalker-v1")
