"""agents/hyperparams/zoo_search.py: rl-zoo3's PPO sampler plus ``log_std_init``."""

from __future__ import annotations

import pytest

optuna = pytest.importorskip("optuna")
pytest.importorskip("rl_zoo3")


def test_the_ppo_sample_keeps_rl_zoo3s_and_adds_log_std_init():
    from agents.hyperparams.zoo_search import LOG_STD_INIT_RANGE, sample_ppo_params

    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0))
    seen = []
    for _ in range(20):
        trial = study.ask()
        params = sample_ppo_params(trial, 2, 4, {})
        kw = params["policy_kwargs"]
        assert set(kw) == {"net_arch", "activation_fn", "log_std_init"}
        assert LOG_STD_INIT_RANGE[0] <= kw["log_std_init"] <= LOG_STD_INIT_RANGE[1]
        assert kw["log_std_init"] == trial.params["log_std_init"]  # recorded in the study
        assert {"n_steps", "batch_size", "gamma", "learning_rate"} <= set(params)
        seen.append(kw["log_std_init"])
        study.tell(trial, 0.0)
    assert min(seen) < -2.0 and max(seen) > -1.0  # the range is searched, not one value


def test_rl_zoo3_looks_the_sampler_up_in_the_dict_that_main_replaces():
    """main() swaps the PPO entry of rl-zoo3's sampler dict; that works only while the
    experiment manager reads that same dict object at each trial."""
    from rl_zoo3 import exp_manager, hyperparams_opt

    assert exp_manager.HYPERPARAMS_SAMPLER is hyperparams_opt.HYPERPARAMS_SAMPLER
