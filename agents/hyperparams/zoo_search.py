"""rl-zoo3's training entry point with PPO samplers fitted to the toe_env walkers.

``python -m agents.hyperparams.zoo_search ARGS`` is ``python -m rl_zoo3.train ARGS`` with
one change: under ``--optimize --algo ppo``, each trial draws its PPO hyperparameters from
:func:`sampler_for` the ``--env`` id:

- ``ToeWalkerPlanar-v1``: :func:`sample_ppo_planar`, a search of the few hyperparameters
  that matter on the planar walker (discount, exploration, step size, epochs, entropy
  bonus, a small network) around the yml entry's fast 16 x 128 rollouts, which it keeps;
- every other id: :func:`sample_ppo_params`, rl-zoo3's own PPO sampler plus
  ``policy_kwargs.log_std_init``.

``--ppo-sampler NAME`` (taken off the command line before rl-zoo3 reads it) picks a sampler
of :data:`NAMED_SAMPLERS` instead: ``planar-rollouts`` (:func:`sample_ppo_planar_rollouts`)
also searches the rollout shape, ``gae_lambda`` and a longer discount, for the planar
walker deciding at mid-stance.

Both draw ``log_std_init`` (the initial log standard deviation of PPO's Gaussian policy,
in action units of the [-1, 1] action box) from :data:`LOG_STD_INIT_RANGE`: rl-zoo3's
sampler replaces ``policy_kwargs`` as a whole, so without this every trial would explore
with ``log_std_init = 0`` (a standard deviation of one action unit), while the useful toe
band on these walkers is found only with narrow exploration (``log_std_init = -2``;
docs/agents.md). Every other argument, the trials table (``report_*.csv``) and the saved
runs are rl-zoo3's.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from typing import Any

#: Range of the searched initial log standard deviation of the PPO policy.
LOG_STD_INIT_RANGE = (-3.0, 0.0)

#: The planar search's ranges. ``gamma`` up to 0.999: a held-out episode lasts up to 1,000
#: steps, and the yml's 0.99 looks about 100 steps ahead; the networks are small (the
#: observation has a few entries and a trial must stay fast).
PLANAR_GAMMA_RANGE = (0.95, 0.999)
PLANAR_LEARNING_RATE_RANGE = (1e-4, 3e-3)
PLANAR_ENT_COEF_RANGE = (1e-8, 1e-2)
PLANAR_N_EPOCHS = (5, 10, 20)
PLANAR_NET_ARCH = {"tiny": [64], "small": [64, 64], "narrow": [32, 32]}


#: The ``planar-rollouts`` search's ranges (:func:`sample_ppo_planar_rollouts`): a discount
#: from 0.99 (the yml's, about 100 steps ahead) to 0.999 (about 1,000, the held-out limit).
ROLLOUT_GAMMA_RANGE = (0.99, 0.999)
ROLLOUT_GAE_LAMBDA = (0.9, 0.95, 0.98, 0.99)
ROLLOUT_N_STEPS = (64, 128, 256)  # per env; the yml's 16 envs kept
ROLLOUT_BATCH_SIZE = (64, 128, 256, 512)
ROLLOUT_LEARNING_RATE_RANGE = (1e-4, 2e-3)
ROLLOUT_N_EPOCHS = (5, 10)
ROLLOUT_NET_ARCH = {"tiny": [64], "small": [64, 64], "narrow": [32, 32],
                    "wide": [128, 128]}
ROLLOUT_LOG_STD_INIT_RANGE = (-3.0, -1.0)


def _suggest_gamma(trial, gamma_range: tuple[float, float]) -> float:
    """A discount in ``gamma_range``, drawn as ``one_minus_gamma`` on a log scale (and kept
    as the trial's ``gamma`` attribute)."""
    lo, hi = gamma_range
    one_minus_gamma = trial.suggest_float("one_minus_gamma", 1.0 - hi, 1.0 - lo, log=True)
    trial.set_user_attr("gamma", 1.0 - one_minus_gamma)
    return 1.0 - one_minus_gamma


def _suggest_policy_kwargs(trial, net: list[int],
                           log_std_range: tuple[float, float]) -> dict[str, Any]:
    """``policy_kwargs``: the network ``net`` for the policy and the value function, and
    ``log_std_init`` drawn from ``log_std_range``."""
    return {"net_arch": {"pi": list(net), "vf": list(net)},
            "log_std_init": trial.suggest_float("log_std_init", *log_std_range)}


def sample_ppo_params(trial, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
    """rl-zoo3's PPO sample plus ``policy_kwargs["log_std_init"]`` from
    :data:`LOG_STD_INIT_RANGE`."""
    from rl_zoo3 import hyperparams_opt

    params = hyperparams_opt.sample_ppo_params(trial, n_actions, n_envs, additional_args)
    params["policy_kwargs"]["log_std_init"] = trial.suggest_float("log_std_init",
                                                                  *LOG_STD_INIT_RANGE)
    return params


def sample_ppo_planar(trial, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
    """The planar walker's PPO sample: ``gamma`` (searched as ``one_minus_gamma``, log
    scale, from :data:`PLANAR_GAMMA_RANGE`), ``learning_rate`` and ``ent_coef`` (log
    scale), ``n_epochs``, the network (``net_arch``, one size for the policy and the value
    function, tanh as SB3's default) and ``log_std_init``. The rest (``n_steps``,
    ``batch_size``, ``gae_lambda``, ``clip_range``, normalisation, env kwargs) stays the
    yml entry's, so every trial trains as fast as the shipped entry."""
    gamma = _suggest_gamma(trial, PLANAR_GAMMA_RANGE)
    net = trial.suggest_categorical("net_arch", list(PLANAR_NET_ARCH))
    return {
        "gamma": gamma,
        "learning_rate": trial.suggest_float("learning_rate", *PLANAR_LEARNING_RATE_RANGE,
                                             log=True),
        "ent_coef": trial.suggest_float("ent_coef", *PLANAR_ENT_COEF_RANGE, log=True),
        "n_epochs": trial.suggest_categorical("n_epochs", list(PLANAR_N_EPOCHS)),
        "policy_kwargs": _suggest_policy_kwargs(trial, PLANAR_NET_ARCH[net], LOG_STD_INIT_RANGE),
    }


def sample_ppo_planar_rollouts(trial, n_actions: int, n_envs: int,
                               additional_args: dict) -> dict[str, Any]:
    """The planar walker's PPO sample with the rollout shape searched too: ``gamma``
    (``one_minus_gamma``, log scale, :data:`ROLLOUT_GAMMA_RANGE`), ``gae_lambda``,
    ``n_steps`` per env (the yml's ``n_envs`` kept), ``batch_size`` (at most one rollout of
    ``n_steps * n_envs`` steps), ``learning_rate`` and ``ent_coef`` (log scale),
    ``n_epochs``, the network (one size for the policy and the value function) and
    ``log_std_init`` (narrower than :data:`LOG_STD_INIT_RANGE`: -1 and above found no toe
    band in the planar search). ``clip_range``, normalisation and env kwargs stay the
    yml entry's."""
    gamma = _suggest_gamma(trial, ROLLOUT_GAMMA_RANGE)
    n_steps = trial.suggest_categorical("n_steps", list(ROLLOUT_N_STEPS))
    batch_size = trial.suggest_categorical("batch_size", list(ROLLOUT_BATCH_SIZE))
    batch_size = min(batch_size, n_steps * n_envs)
    net = trial.suggest_categorical("net_arch", list(ROLLOUT_NET_ARCH))
    return {
        "gamma": gamma,
        "gae_lambda": trial.suggest_categorical("gae_lambda", list(ROLLOUT_GAE_LAMBDA)),
        "n_steps": n_steps,
        "batch_size": batch_size,
        "learning_rate": trial.suggest_float("learning_rate", *ROLLOUT_LEARNING_RATE_RANGE,
                                             log=True),
        "ent_coef": trial.suggest_float("ent_coef", *PLANAR_ENT_COEF_RANGE, log=True),
        "n_epochs": trial.suggest_categorical("n_epochs", list(ROLLOUT_N_EPOCHS)),
        "policy_kwargs": _suggest_policy_kwargs(trial, ROLLOUT_NET_ARCH[net],
                                                ROLLOUT_LOG_STD_INIT_RANGE),
    }


#: Samplers picked by name with ``--ppo-sampler NAME`` (whatever the env id).
NAMED_SAMPLERS: dict[str, Callable[..., dict[str, Any]]] = {
    "planar": sample_ppo_planar,
    "planar-rollouts": sample_ppo_planar_rollouts,
    "zoo": sample_ppo_params,
}

#: Env ids with a PPO sampler of their own; the others use :func:`sample_ppo_params`.
PPO_SAMPLERS: dict[str, Callable[..., dict[str, Any]]] = {
    "ToeWalkerPlanar-v1": sample_ppo_planar,
}


def sampler_for(env_id: str) -> Callable[..., dict[str, Any]]:
    """The PPO sampler of ``env_id``: its entry of :data:`PPO_SAMPLERS`, else
    :func:`sample_ppo_params`."""
    return PPO_SAMPLERS.get(env_id, sample_ppo_params)


def pop_sampler_name(argv: list[str]) -> tuple[str | None, list[str]]:
    """``--ppo-sampler NAME`` (or ``--ppo-sampler=NAME``) taken out of ``argv``: ``(NAME or
    None, the rest)``. Raises ``SystemExit`` naming the flag when NAME is missing or not a
    key of :data:`NAMED_SAMPLERS`."""
    parser = argparse.ArgumentParser(prog="python -m agents.hyperparams.zoo_search",
                                     add_help=False)
    parser.add_argument("--ppo-sampler", choices=sorted(NAMED_SAMPLERS), default=None)
    known, rest = parser.parse_known_args(argv)
    return known.ppo_sampler, rest


def env_of(argv: list[str]) -> str:
    """The ``--env`` value of rl-zoo3's command line ``argv`` (its default when absent)."""
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("--env", default="CartPole-v1")  # rl_zoo3.train's default
    return str(parser.parse_known_args(argv)[0].env)


def main() -> None:
    """Run ``rl_zoo3.train.train()`` (it reads ``sys.argv``) with the ``--ppo-sampler``
    named sampler, else the ``--env`` id's :func:`sampler_for`, as rl-zoo3's PPO sampler."""
    from rl_zoo3 import hyperparams_opt
    from rl_zoo3.train import train

    name, rest = pop_sampler_name(sys.argv[1:])
    sys.argv[1:] = rest
    sampler = NAMED_SAMPLERS[name] if name is not None else sampler_for(env_of(rest))
    # exp_manager looks the sampler up in this dict at each trial (it imports the dict itself)
    hyperparams_opt.HYPERPARAMS_SAMPLER["ppo"] = sampler
    train()


if __name__ == "__main__":
    main()
