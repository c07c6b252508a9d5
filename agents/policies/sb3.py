"""A trained Stable-Baselines3 agent as a policy, loaded from its run directory
(:mod:`agents.rundir`: the format training writes; loading does not import the trainer).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import toe_env  # noqa: F401  (registers the ids)

from ..rundir import (
    ALGOS,
    RunDirError,
    checkpoints,
    read_run_config,
    saved_model_problem,
    trained_interface,
)
from .base import PolicyError, plant_of


class SB3Policy:
    """A trained SB3 agent from a run directory (``model.zip`` + ``vecnormalize.pkl``).

    The observation is normalised by the run's saved :class:`VecNormalize`, loaded with
    SB3's own ``VecNormalize.load`` and frozen (``training = False``), before
    ``model.predict(deterministic=True)``.

    Which model: ``checkpoint`` picks a checkpoint file (with the matching VecNormalize
    checkpoint); without it, the final ``model.zip`` when it reads whole, else the newest
    checkpoint that does (a run cut off before its final files, or a damaged
    ``model.zip``; each file passed over is named on stderr). "Reads whole" is
    :func:`agents.rundir.saved_model_problem`, the check resume uses. ``model_path`` is the
    file loaded."""

    def __init__(self, run_dir: str | Path, checkpoint: str | Path | None = None,
                 name: str | None = None, deterministic: bool = True):
        self.run_dir = Path(run_dir)
        cfg = read_run_config(self.run_dir)
        self.algo = cfg["algo"]
        self.env_id = cfg["env_id"]
        normalized = bool(cfg.get("normalize"))
        if checkpoint is not None:
            model_path = Path(checkpoint)
            m = re.fullmatch(r"model_(\d+)_steps\.zip", model_path.name)
            if m is None:
                raise PolicyError(f"checkpoint {model_path} is not a checkpoint model file "
                                  "(model_<N>_steps.zip)")
            candidates = [(model_path,
                           model_path.with_name(f"vecnormalize_{m.group(1)}_steps.pkl"))]
        else:
            candidates = [(self.run_dir / "model.zip", self.run_dir / "vecnormalize.pkl")]
            if not candidates[0][0].exists():
                candidates = []
            candidates += [(ck["model"], ck["vecnormalize"]) for ck in checkpoints(self.run_dir)]
            if not candidates:
                raise PolicyError(f"run dir {self.run_dir} has neither model.zip nor a "
                                  "checkpoint")
        problems = []
        for model_path, vn_path in candidates:
            problem = saved_model_problem(model_path, vn_path, normalized)
            if problem is None:
                break
            problems.append(problem)
            if len(candidates) > 1:
                print(f"run dir {self.run_dir}: {problem}; passing over it", file=sys.stderr)
        else:
            raise PolicyError(f"no model of run dir {self.run_dir} reads whole: "
                              f"{'; '.join(problems)}")
        #: The model file loaded [path]: model.zip or a checkpoint's.
        self.model_path = model_path
        self.model = _load_model(self.run_dir, self.algo, model_path)
        #: The run's frozen VecNormalize, or None for a run trained without normalisation.
        self.vec_normalize = None
        #: The interface the agent was trained on (:func:`agents.rundir.trained_interface`:
        #: {} for the id's own); the evaluation builds its env with it.
        self.trained_interface = trained_interface(cfg)
        env = _trained_env(self.run_dir, self.env_id, self.trained_interface,
                           self.model, model_path)
        try:
            if vn_path.exists():
                self.vec_normalize = _load_vec_normalize(vn_path, env)
        finally:
            env.close()  # normalize_obs needs only the statistics
        self.deterministic = deterministic
        self.name = name or f"{self.algo.upper()} ({self.run_dir.name})"
        #: Where the agent was trained to act (the plant's ``decision``), None where the
        #: run did not set it (the id's own).
        self.decision: str | None = self.trained_interface.get("decision")

    def reset(self, env) -> None:
        """A :class:`PolicyError` unless the env serves the agent as in training: the same
        observation shape, and the decision point the run set, if it set one (the plant's
        ``decision``)."""
        space = self.model.observation_space
        if env.observation_space.shape != space.shape:
            raise PolicyError(f"{self.name} was trained on observations of shape "
                              f"{space.shape}, the env gives {env.observation_space.shape} "
                              f"(trained with {self.trained_interface or 'the id default'})")
        decision = plant_of(env).decision
        if self.decision is not None and decision != self.decision:
            raise PolicyError(f"{self.name} was trained to act at decision="
                              f"{self.decision!r}; the env decides at {decision!r}")

    def act(self, obs, info) -> np.ndarray:
        obs = np.asarray(obs)
        if self.vec_normalize is not None:
            obs = np.asarray(self.vec_normalize.normalize_obs(obs), dtype=np.float32)
        action, _ = self.model.predict(obs, deterministic=self.deterministic)
        return np.asarray(action, dtype=np.float32)

    def as_dict(self) -> dict:
        return {"kind": "sb3", "name": self.name, "algo": self.algo,
                "run_dir": str(self.run_dir), "num_timesteps": int(self.model.num_timesteps)}


def _load_model(run_dir: Path, algo: str, model_path: Path):
    """The model file ``model_path`` loaded as the ``algo`` of the run's config.yml; a
    :class:`RunDirError` naming that entry when it does not load as one (config.yml says
    ``sac`` beside a PPO model) or holds another algorithm's policy."""
    cls = ALGOS[algo]
    mismatch = (f"{run_dir / 'config.yml'}: entry algo is {algo!r}, but {model_path} is not "
                f"a {cls.__name__} model")
    try:
        model = cls.load(str(model_path), device="cpu")
    except (AttributeError, KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise RunDirError(f"{mismatch} ({type(exc).__name__}: {exc})") from None
    policies = tuple(getattr(cls, "policy_aliases", {}).values())
    if policies and not isinstance(model.policy, policies):
        raise RunDirError(f"{mismatch} (its policy is a {type(model.policy).__name__})")
    return model


def _trained_env(run_dir: Path, env_id: str, interface: dict, model, model_path: Path):
    """``gym.make(env_id, **interface)``, the env the run's agent was trained on (its
    config.yml), checked against the saved model: a :class:`RunDirError` naming the
    config's env arguments when they are not the env's, or when its observations are not
    of the shape ``model`` was trained on."""
    cfg_path = run_dir / "config.yml"
    try:
        env = gym.make(env_id, **interface)
    except (TypeError, ValueError) as exc:
        raise RunDirError(f"{cfg_path}: entry hyperparams.env_kwargs {interface} does not "
                          f"make {env_id} ({exc})") from None
    shape, trained = env.observation_space.shape, model.observation_space.shape
    if shape != trained:
        env.close()
        raise RunDirError(f"{cfg_path}: {env_id} made with its env arguments "
                          f"{interface or '(none)'} gives observations of shape {shape}, but "
                          f"{model_path} was trained on shape {trained}")
    return env


def _load_vec_normalize(path: Path, env: gym.Env):
    """SB3's ``VecNormalize.load`` on ``env`` as a one-env stand-in (it checks the spaces
    against the saved ones); frozen, observations only."""
    # (SB3 imported here: it takes seconds, and the CLI's other commands do not need it)
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    vn = VecNormalize.load(str(path), DummyVecEnv([lambda: env]))
    vn.training = False
    vn.norm_reward = False
    return vn
