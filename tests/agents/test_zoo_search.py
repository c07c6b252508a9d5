"""agents/hyperparams/zoo_search.py: the PPO samplers handed to rl-zoo3's Optuna path."""

from __future__ import annotations

import pytest

optuna = pytest.importorskip("optuna")
pytest.importorskip("rl_zoo3")


def _samples(sampler, n=30):
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0))
    out = []
    for _ in range(n):
        trial = study.ask()
        out.append((trial, sampler(trial, 2, 16, {})))
        study.tell(trial, 0.0)
    return out


def test_the_ppo_sample_keeps_rl_zoo3s_and_adds_log_std_init():
    from agents.hyperparams.zoo_search import LOG_STD_INIT_RANGE, sample_ppo_params

    seen = []
    for trial, params in _samples(sample_ppo_params, 20):
        kw = params["policy_kwargs"]
        assert set(kw) == {"net_arch", "activation_fn", "log_std_init"}
        assert LOG_STD_INIT_RANGE[0] <= kw["log_std_init"] <= LOG_STD_INIT_RANGE[1]
        assert kw["log_std_init"] == trial.params["log_std_init"]  # recorded in the study
        assert {"n_steps", "batch_size", "gamma", "learning_rate"} <= set(params)
        seen.append(kw["log_std_init"])
    assert min(seen) < -2.0 and max(seen) > -1.0  # the range is searched, not one value


def test_the_planar_sample_searches_its_ranges_and_keeps_the_yml_rollouts():
    from agents.hyperparams import zoo_search as zs

    samples = _samples(zs.sample_ppo_planar)
    for trial, params in samples:
        # the rollout shape and the rest stay the yml entry's: not in the sample
        assert set(params) == {"gamma", "learning_rate", "ent_coef", "n_epochs",
                               "policy_kwargs"}
        assert zs.PLANAR_GAMMA_RANGE[0] <= params["gamma"] <= zs.PLANAR_GAMMA_RANGE[1]
        assert params["gamma"] == pytest.approx(1.0 - trial.params["one_minus_gamma"])
        assert trial.user_attrs["gamma"] == params["gamma"]
        lo, hi = zs.PLANAR_LEARNING_RATE_RANGE
        assert lo <= params["learning_rate"] <= hi
        lo, hi = zs.PLANAR_ENT_COEF_RANGE
        assert lo <= params["ent_coef"] <= hi
        assert params["n_epochs"] in zs.PLANAR_N_EPOCHS
        kw = params["policy_kwargs"]
        assert set(kw) == {"net_arch", "log_std_init"}
        layers = zs.PLANAR_NET_ARCH[trial.params["net_arch"]]
        assert kw["net_arch"] == {"pi": layers, "vf": layers}
        assert kw["log_std_init"] == trial.params["log_std_init"]
    gammas = [p["gamma"] for _, p in samples]
    assert min(gammas) < 0.97 and max(gammas) > 0.99  # up towards 0.999, not one value
    assert len({t.params["net_arch"] for t, _ in samples}) == len(zs.PLANAR_NET_ARCH)


def test_the_planar_sample_takes_the_shipped_entry_as_an_enqueued_trial():
    """The reference trial of the search README: its fixed params give the yml's values."""
    from agents.hyperparams.zoo_search import sample_ppo_planar

    study = optuna.create_study()
    study.enqueue_trial({"one_minus_gamma": 0.01, "net_arch": "small", "learning_rate": 3e-4,
                         "ent_coef": 1e-8, "n_epochs": 10, "log_std_init": -2.0})
    params = sample_ppo_planar(study.ask(), 2, 16, {})
    assert params["gamma"] == pytest.approx(0.99)
    assert params["learning_rate"] == 3e-4 and params["n_epochs"] == 10
    assert params["policy_kwargs"] == {"net_arch": {"pi": [64, 64], "vf": [64, 64]},
                                       "log_std_init": -2.0}


def test_main_picks_the_sampler_of_the_env_on_the_command_line():
    from agents.hyperparams import zoo_search as zs

    assert zs.env_of(["--algo", "ppo", "--env", "ToeWalkerPlanar-v1", "-n", "10"]) \
        == "ToeWalkerPlanar-v1"
    assert zs.env_of(["--algo", "ppo"]) == "CartPole-v1"  # rl_zoo3.train's default
    assert zs.sampler_for("ToeWalkerPlanar-v1") is zs.sample_ppo_planar
    assert zs.sampler_for("ToeWalker-v1") is zs.sample_ppo_params


def test_rl_zoo3_looks_the_sampler_up_in_the_dict_that_main_replaces():
    """main() swaps the PPO entry of rl-zoo3's sampler dict; that works only while the
    experiment manager reads that same dict object at each trial."""
    from rl_zoo3 import exp_manager, hyperparams_opt

    assert exp_manager.HYPERPARAMS_SAMPLER is hyperparams_opt.HYPERPARAMS_SAMPLER


def test_the_rollouts_sample_searches_the_rollout_shape_and_a_long_discount():
    from agents.hyperparams import zoo_search as zs

    samples = _samples(zs.sample_ppo_planar_rollouts, 40)
    for trial, params in samples:
        assert set(params) == {"gamma", "gae_lambda", "n_steps", "batch_size",
                               "learning_rate", "ent_coef", "n_epochs", "policy_kwargs"}
        assert zs.ROLLOUT_GAMMA_RANGE[0] <= params["gamma"] <= zs.ROLLOUT_GAMMA_RANGE[1]
        assert params["gamma"] == pytest.approx(1.0 - trial.params["one_minus_gamma"])
        assert params["gae_lambda"] in zs.ROLLOUT_GAE_LAMBDA
        assert params["n_steps"] in zs.ROLLOUT_N_STEPS
        assert params["batch_size"] <= params["n_steps"] * 16  # one rollout of 16 envs
        lo, hi = zs.ROLLOUT_LOG_STD_INIT_RANGE
        assert lo <= params["policy_kwargs"]["log_std_init"] <= hi
        layers = zs.ROLLOUT_NET_ARCH[trial.params["net_arch"]]
        assert params["policy_kwargs"]["net_arch"] == {"pi": layers, "vf": layers}
    assert len({p["n_steps"] for _, p in samples}) == len(zs.ROLLOUT_N_STEPS)
    assert len({p["gae_lambda"] for _, p in samples}) == len(zs.ROLLOUT_GAE_LAMBDA)
    # a batch larger than one rollout is cut to the rollout (2 envs x 64 steps here)
    study = optuna.create_study()
    study.enqueue_trial({"n_steps": 64, "batch_size": 512})
    assert zs.sample_ppo_planar_rollouts(study.ask(), 2, 2, {})["batch_size"] == 128


def test_the_sampler_flag_is_taken_off_the_command_line():
    from agents.hyperparams import zoo_search as zs

    name, rest = zs.pop_sampler_name(["--algo", "ppo", "--ppo-sampler", "planar-rollouts",
                                      "--env", "ToeWalkerPlanar-v1"])
    assert name == "planar-rollouts"
    assert rest == ["--algo", "ppo", "--env", "ToeWalkerPlanar-v1"]
    assert zs.pop_sampler_name(["--algo", "ppo"]) == (None, ["--algo", "ppo"])
    with pytest.raises(SystemExit):
        zs.pop_sampler_name(["--ppo-sampler", "nope"])
