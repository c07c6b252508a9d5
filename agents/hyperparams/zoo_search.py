"""rl-zoo3's training entry point with a PPO sampler that also searches ``log_std_init``.

``python -m agents.hyperparams.zoo_search ARGS`` is ``python -m rl_zoo3.train ARGS`` with one
change: under ``--optimize --algo ppo``, each trial draws ``policy_kwargs.log_std_init``
(the initial log standard deviation of PPO's Gaussian policy, in action units of the
[-1, 1] action box) uniformly from [-3, 0] on top of rl-zoo3's own PPO sampler. rl-zoo3's
sampler replaces ``policy_kwargs`` as a whole, so without this every trial would explore
with ``log_std_init = 0`` (a standard deviation of one action unit), while the useful toe
band on these walkers is found only with narrow exploration (``log_std_init = -2``;
docs/agents.md). Every other argument, the trials table (``report_*.csv``) and the
saved runs are rl-zoo3's.
"""

from __future__ import annotations

from typing import Any

#: Range of the searched initial log standard deviation of the PPO policy.
LOG_STD_INIT_RANGE = (-3.0, 0.0)


def sample_ppo_params(trial, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
    """rl-zoo3's PPO sample plus ``policy_kwargs["log_std_init"]`` from
    :data:`LOG_STD_INIT_RANGE`."""
    from rl_zoo3 import hyperparams_opt

    params = hyperparams_opt.sample_ppo_params(trial, n_actions, n_envs, additional_args)
    params["policy_kwargs"]["log_std_init"] = trial.suggest_float("log_std_init",
                                                                  *LOG_STD_INIT_RANGE)
    return params


def main() -> None:
    """Run ``rl_zoo3.train.train()`` (it reads ``sys.argv``) with :func:`sample_ppo_params`
    as rl-zoo3's PPO sampler."""
    from rl_zoo3 import hyperparams_opt
    from rl_zoo3.train import train

    # exp_manager looks the sampler up in this dict at each trial (it imports the dict itself)
    hyperparams_opt.HYPERPARAMS_SAMPLER["ppo"] = sample_ppo_params
    train()


if __name__ == "__main__":
    main()
