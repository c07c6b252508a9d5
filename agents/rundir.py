"""The run-directory format: what a training run leaves on disk, and how it is read.

Training (:mod:`agents.train`) writes run directories; loading a trained agent
(:class:`agents.policies.sb3.SB3Policy`), resuming and the comparison's reuse check read
them. All of them depend on this module, and it on none of them, so loading an agent does
not import the trainer (rl-zoo3 keeps its ``ALGOS`` and run-folder helpers in its
``utils.py`` the same way).

A run directory holds::

    config.yml            algo, env id, seed, n_timesteps, n_envs, normalize, hyperparams
    config.yml.sha256     its checksum (sha256sum's format): a damaged config.yml is refused
    command.txt           the exact command line(s) (one line per start/resume): the
                          user's, also for a run compare trains in a worker process
    versions.json         toe_env, SB3, torch, gymnasium, numpy versions; git commit
    checkpoints/          model_<N>_steps.zip + vecnormalize_<N>_steps.pkl
                          (+ replay_buffer_<N>_steps.pkl for the off-policy algos), one of them at
                          the last timestep
    tb/                   TensorBoard logs
    model.zip, vecnormalize.pkl   the final model and normalisation statistics
    state.json            num_timesteps reached, whether the run is complete, the wall
                          time of its training [s] (train_seconds: null when not known)
    residual_base.json    a residual run's base heights, when given as a file (BASE_FILE)

and beside it ``<run dir>.lock``, the lock of the process training in it (agents/fileio.py).

Here: the algorithm table (:data:`ALGO_SPECS`, :data:`ALGOS`, :data:`OFF_POLICY`), the
config (:func:`read_run_config`, :func:`write_run_config`), checkpoints
(:func:`checkpoints`), state (:func:`read_state`, :func:`write_state`,
:func:`training_seconds`), provenance
(:func:`versions`, :func:`command_line`, :func:`append_command`), the interface a run
was trained on (:func:`trained_interface`) and the check that a saved model reads whole
(:func:`saved_model_problem`).
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.metadata
import json
import pickle
import platform
import re
import shlex
import subprocess
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import yaml

import toe_env
from toe_env.fileio import write_text_atomic

#: Where a run dir keeps a residual base given as a heights file (``train`` copies it
#: there, so the run reloads with the heights it was trained on).
BASE_FILE = "residual_base.json"


@dataclass(frozen=True)
class AlgoSpec:
    """One learning algorithm ``train`` can run: where its class lives and what its
    checkpoints hold.

    Attributes:
        name: the ``--algo`` name (rl-zoo3's name for it too).
        package: the distribution that provides it (named in the error when missing).
        module, class_name: where the class is imported from.
        replay_buffer: off-policy; checkpoints also save its replay buffer.
        summary: one line for the CLI help.
    """
    name: str
    package: str
    module: str
    class_name: str
    replay_buffer: bool
    summary: str

    def load_class(self):
        """The algorithm's class (imported here, so that the registry costs nothing)."""
        try:
            module = importlib.import_module(self.module)
        except ImportError:
            raise ImportError(f"--algo {self.name} needs {self.package}: "
                              f"pip install {self.package}") from None
        return getattr(module, self.class_name)


#: Every algorithm ``toe-walker train --algo`` knows, keyed by name. A new one is one
#: entry here and one agents/hyperparams/<name>.yml.
ALGO_SPECS: dict[str, AlgoSpec] = {s.name: s for s in (
    AlgoSpec("ppo", "stable-baselines3", "stable_baselines3", "PPO", False,
             "proximal policy optimisation (on-policy)"),
    AlgoSpec("sac", "stable-baselines3", "stable_baselines3", "SAC", True,
             "soft actor-critic (off-policy)"),
    AlgoSpec("td3", "stable-baselines3", "stable_baselines3", "TD3", True,
             "twin delayed DDPG (off-policy)"),
    AlgoSpec("tqc", "sb3-contrib", "sb3_contrib", "TQC", True,
             "truncated quantile critics (off-policy, sample-efficient)"),
    AlgoSpec("crossq", "sb3-contrib", "sb3_contrib", "CrossQ", True,
             "CrossQ: SAC with batch-normalised critics, no target networks"),
    AlgoSpec("ars", "sb3-contrib", "sb3_contrib", "ARS", False,
             "augmented random search over linear (or MLP) policies"),
)}
ALGO_NAMES = tuple(ALGO_SPECS)


def check_algo(algo: str) -> None:
    """The one check of an algo name: a ValueError naming the known ones."""
    if algo not in ALGO_SPECS:
        raise ValueError(f"unknown algo {algo!r}; known: {', '.join(ALGO_NAMES)}")


class _Algos(dict):
    """name -> algorithm class, imported on first use."""

    def __missing__(self, key):
        check_algo(key)
        self[key] = ALGO_SPECS[key].load_class()
        return self[key]


ALGOS = _Algos()
#: The algorithms whose checkpoints include a replay buffer.
OFF_POLICY = tuple(name for name, spec in ALGO_SPECS.items() if spec.replay_buffer)


class RunDirError(ValueError):
    """A run directory that is missing or incomplete; the message names what."""


# --------------------------------------------------------------------------------------
# Run directories.

def next_run_dir(log_dir: str | Path, algo: str, env_id: str) -> Path:
    """Make ``log_dir/algo/env_id_<k>`` with the next free k (rl-zoo3's naming) and return
    it; made here, so two trainings started together never get the same one."""
    base = Path(log_dir) / algo
    base.mkdir(parents=True, exist_ok=True)
    ids = [int(m.group(1)) for p in base.iterdir()
           if (m := re.fullmatch(re.escape(env_id) + r"_(\d+)", p.name))]
    k = max(ids, default=0) + 1
    while True:
        try:
            (base / f"{env_id}_{k}").mkdir()
            return base / f"{env_id}_{k}"
        except FileExistsError:
            k += 1


#: Beside config.yml: its sha256 in ``sha256sum``'s format (``sha256sum -c`` checks it in
#: the run dir), written with it, so that a config.yml damaged later is refused rather than
#: read as another task. A run dir without one (made before it was written) is read as it is.
CONFIG_CHECKSUM = "config.yml.sha256"


def read_run_config(run_dir: str | Path) -> dict:
    """``run_dir/config.yml``, checked: a RunDirError naming the file when it is unreadable,
    does not match its checksum (:data:`CONFIG_CHECKSUM`) or holds an entry of the wrong
    kind (:func:`config_problem`). The one reader of a run's config: resume, loading an
    agent and compare's reuse check all go through it."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise RunDirError(f"run dir {run_dir} does not exist")
    cfg = run_dir / "config.yml"
    if not cfg.exists():
        raise RunDirError(f"run dir {run_dir} has no config.yml (not a toe-walker run dir)")
    raw = b""
    try:
        raw = cfg.read_bytes()
        data = yaml.safe_load(raw)
    except (OSError, yaml.YAMLError) as exc:
        data = str(exc).splitlines()[0]
    if not isinstance(data, dict) or not all(k in data for k in ("algo", "env_id", "n_timesteps")):
        why = data if isinstance(data, str) else "it lacks algo, env_id or n_timesteps"
        raise RunDirError(f"{cfg} is unreadable ({why}; truncated?): the run's settings are "
                          "lost, so it cannot be resumed; train it again into another "
                          f"--run-dir (or delete {run_dir} first)")
    checksum = run_dir / CONFIG_CHECKSUM
    if checksum.exists():
        recorded = checksum.read_text().split()[:1]
        if recorded != [hashlib.sha256(raw).hexdigest()]:
            raise RunDirError(f"{cfg} does not match its checksum {checksum} (damaged, cut "
                              "off or edited since the run was made): refusing to load or "
                              "resume another task than the one trained; if the edit was "
                              f"deliberate, delete {checksum.name}")
    problem = config_problem(data)
    if problem:
        raise RunDirError(f"{cfg}: {problem}; the run cannot be loaded or resumed as it is")
    return data


def config_problem(cfg: dict) -> str | None:
    """None when the entries of a run's config (read from config.yml) are of the kinds
    ``train`` writes, else what is wrong, naming the entry: ``algo`` a known algorithm,
    ``env_id`` a registered id, ``n_timesteps`` and ``seed`` integers, ``hyperparams`` a
    mapping (its ``env_kwargs`` a mapping or an expression string), ``residual`` and
    ``curriculum`` null or a mapping (the residual's ``base`` a string, its ``scale`` a
    number)."""
    def bad(entry: str, value, wanted: str) -> str:
        text = repr(value)
        return f"entry {entry} is {text[:80] + '...' if len(text) > 80 else text}, not {wanted}"

    def integer(value) -> bool:
        return isinstance(value, int) and not isinstance(value, bool)

    if cfg["algo"] not in ALGO_SPECS:
        return bad("algo", cfg["algo"], f"one of {', '.join(ALGO_NAMES)}")
    if not isinstance(cfg["env_id"], str) or cfg["env_id"] not in gym.registry:
        return bad("env_id", cfg["env_id"], "a registered env id")
    if not (integer(cfg["n_timesteps"]) and cfg["n_timesteps"] > 0):
        return bad("n_timesteps", cfg["n_timesteps"], "a positive integer")
    if "seed" in cfg and not (integer(cfg["seed"]) and cfg["seed"] >= 0):
        return bad("seed", cfg["seed"], "an integer >= 0")
    hp = cfg.get("hyperparams", {})
    if not isinstance(hp, dict):
        return bad("hyperparams", hp, "a mapping of hyperparameters")
    if not isinstance(hp.get("env_kwargs") or {}, (dict, str)):
        return bad("hyperparams.env_kwargs", hp["env_kwargs"], "a mapping of env arguments")
    residual = cfg.get("residual")
    if residual is not None:
        if not isinstance(residual, dict):
            return bad("residual", residual, "null or a mapping with base and scale")
        if not isinstance(residual.get("base"), str):
            return bad("residual.base", residual.get("base"), "a base policy's name or file")
        scale = residual.get("scale")
        if isinstance(scale, bool) or not isinstance(scale, (int, float)):
            return bad("residual.scale", scale, "a number")
    if not isinstance(cfg.get("curriculum") or {}, dict):
        return bad("curriculum", cfg["curriculum"], "null or a mapping with start and ramp")
    return None


#: The training env arguments that shape what a run's agent sees, what its action means
#: and where it acts. An agent is evaluated on an env made with the same
#: (:func:`trained_interface`): the run records the env it was trained on, the evaluation
#: (:mod:`agents.evaluate`) builds that env; the policy itself does not say how an env is
#: built. (Needed while a YAML's ``env_kwargs`` or ``--env-kwargs`` may still set a
#: decision point or an observation form beside the id's own: issue 23, item 1.)
TRAINED_INTERFACE_ARGS = ("decision", "observation", "observe_slope", "action_mode")


def trained_interface(cfg: dict) -> dict:
    """The :data:`TRAINED_INTERFACE_ARGS` a run was trained with (from its config,
    :func:`read_run_config`), ``{}`` for a run trained on the id's own interface."""
    train_kwargs = (cfg.get("hyperparams") or {}).get("env_kwargs") or {}
    if not isinstance(train_kwargs, dict):
        return {}
    return {k: train_kwargs[k] for k in TRAINED_INTERFACE_ARGS if k in train_kwargs}


def checkpoint_paths(ck_dir: Path, n: int) -> dict:
    """The files of checkpoint ``n`` in ``ck_dir`` (the model file marks it as written)."""
    return {"num_timesteps": n, "model": ck_dir / f"model_{n}_steps.zip",
            "vecnormalize": ck_dir / f"vecnormalize_{n}_steps.pkl",
            "replay_buffer": ck_dir / f"replay_buffer_{n}_steps.pkl"}


def checkpoints(run_dir: str | Path) -> list[dict]:
    """The checkpoints of ``run_dir`` whose model file exists, newest first (see
    :func:`checkpoint_paths`); whether their files read whole is checked on loading."""
    ck = Path(run_dir) / "checkpoints"
    if not ck.is_dir():
        return []
    found = [int(m.group(1)) for p in ck.iterdir()
             if (m := re.fullmatch(r"model_(\d+)_steps\.zip", p.name))]
    return [checkpoint_paths(ck, n) for n in sorted(found, reverse=True)]


def latest_checkpoint(run_dir: str | Path) -> dict | None:
    found = checkpoints(run_dir)
    return found[0] if found else None


def read_state(run_dir: str | Path, warn: bool = True) -> dict:
    """``state.json`` of ``run_dir`` ({} when there is none). An unreadable one (from a
    run cut off while writing it before state.json was written atomically) is named on
    stderr (unless not ``warn``) and read as {}: the run counts as not complete, and a
    resume continues it from its newest intact checkpoint."""
    p = Path(run_dir) / "state.json"
    if not p.exists():
        return {}
    try:
        state = json.loads(p.read_text())
        if not isinstance(state, dict):
            raise TypeError("not a JSON object")
    except (OSError, ValueError, TypeError) as exc:
        if warn:
            print(f"{p} is unreadable ({exc}); taking the run as not complete: a resume "
                  "continues it from its newest intact checkpoint", file=sys.stderr)
        return {}
    return state


def write_state(run_dir: Path, n: int, complete: bool, train_seconds: float | None) -> None:
    """Write ``state.json``: ``n`` timesteps reached, whether the run is ``complete``, and
    ``train_seconds``, the wall time [s] its training took so far (its start and every
    resume; None when a part of it is not known, see :func:`training_seconds`)."""
    seconds = None if train_seconds is None else round(float(train_seconds), 1)
    write_text_atomic(run_dir / "state.json", json.dumps(
        {"num_timesteps": n, "complete": complete, "train_seconds": seconds}, indent=2) + "\n")


def training_seconds(run_dir: str | Path) -> float | None:
    """The wall time [s] of a run's training, from its start to its end over every resume,
    as ``state.json`` records it (:func:`agents.train.train` writes it at the end of each
    start or resume and on Ctrl-C); None when it is not known: a run trained before the
    time was recorded, or one of whose starts or resumes was killed or failed before it
    recorded its own time. (An unreadable state.json is None too, without a message:
    :func:`completed_timesteps`, which every reader of a run asks first, names it.)"""
    seconds = read_state(run_dir, warn=False).get("train_seconds")
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)):
        return None
    return float(seconds)


def versions() -> dict:
    """The versions of the packages a run's figures depend on, and the git commit of the
    code (whether it had uncommitted changes): a run's ``versions.json``."""
    # (torch and SB3 imported here: they take seconds, and only a run needs them)
    import gymnasium
    import numpy
    import stable_baselines3
    import torch

    out = {"toe_env": toe_env.__version__, "stable_baselines3": stable_baselines3.__version__,
           "torch": torch.__version__, "gymnasium": gymnasium.__version__,
           "numpy": numpy.__version__, "python": platform.python_version()}
    # The compiled physics: another numba/LLVM can round the last bits differently, and
    # training runs amplify that (docs/agents.md).
    for name in ("numba", "llvmlite", "scipy"):
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    here = Path(toe_env.__file__).parent

    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=here, capture_output=True, text=True,
                              timeout=5, check=False).stdout.strip()

    try:
        out["git_commit"] = git("rev-parse", "HEAD") or None
        # uncommitted changes to the code (not to the reports a run writes)
        out["git_dirty"] = bool(git("status", "--porcelain", "--", ":/toe_env", ":/agents",
                                    ":/urdf")) if out["git_commit"] else None
    except (OSError, subprocess.SubprocessError):
        out["git_commit"] = out["git_dirty"] = None
    return out


def command_line() -> str:
    """This process's command line, shell-quoted (a run's ``command.txt``)."""
    argv = getattr(sys, "orig_argv", None) or [sys.executable] + sys.argv
    return " ".join(shlex.quote(a) for a in argv)


def append_command(run_dir: Path, command: str | None = None) -> None:
    """Add ``command`` (default this process's, :func:`command_line`) as a line of
    ``run_dir/command.txt``."""
    # appended, not replaced: a line cut off by a kill loses only itself
    with open(run_dir / "command.txt", "a") as f:
        f.write((command_line() if command is None else command) + "\n")


def write_run_config(run_dir: Path, cfg: dict) -> None:
    """Write ``run_dir/config.yml`` atomically (its presence marks a run dir), then its
    checksum :data:`CONFIG_CHECKSUM`."""
    text = yaml.safe_dump(cfg, sort_keys=False)
    write_text_atomic(run_dir / "config.yml", text)
    write_text_atomic(run_dir / CONFIG_CHECKSUM,
                      f"{hashlib.sha256(text.encode()).hexdigest()}  config.yml\n")


# What reading a cut-off or damaged file raises (SB3 reports a bad zip as ValueError).
UNREADABLE = (OSError, EOFError, pickle.UnpicklingError, zipfile.BadZipFile, ValueError)


def model_file_problem(path: str | Path) -> str | None:
    """None when ``path`` reads as a whole SB3 model zip, else what is wrong with it.
    Whole: its members ``data`` and ``policy.pth`` are there and every member's CRC
    holds. (The members are checked too because the first half of a model zip can open
    as a zip of its own: the torch archive stored inside it.) A missing file is a problem
    too. The one integrity check of a saved model: resume, compare's reuse check and
    :class:`agents.policies.SB3Policy` all use it (through :func:`saved_model_problem`)."""
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as z:
            missing = {"data", "policy.pth"} - set(z.namelist())
            bad = None if missing else z.testzip()
    except (OSError, zipfile.BadZipFile) as exc:
        return f"{path.name}: {exc}"
    if missing:
        return f"{path.name}: not a whole SB3 model file (no {', '.join(sorted(missing))})"
    return f"{path.name}: member {bad} is damaged" if bad else None


def saved_model_problem(model: str | Path, vecnormalize: str | Path,
                        normalized: bool) -> str | None:
    """None when the model file ``model`` reads whole (:func:`model_file_problem`) and,
    for a run trained with normalisation (``normalized``), its VecNormalize file
    ``vecnormalize`` unpickles; else what is wrong, naming the file."""
    problem = model_file_problem(model)
    if problem is None and normalized:
        vecnormalize = Path(vecnormalize)
        try:
            with open(vecnormalize, "rb") as f:
                pickle.load(f)
        except UNREADABLE as exc:
            problem = f"{vecnormalize.name}: {exc}"
    return problem


def completed_timesteps(run_dir: str | Path, total: int, normalized: bool) -> int | None:
    """The timesteps of ``run_dir`` when it is complete up to ``total``: state.json says
    so and model.zip (and vecnormalize.pkl if ``normalized``) read whole; else None, with
    the reason on stderr when state.json says complete but a final file is damaged."""
    run_dir = Path(run_dir)
    state = read_state(run_dir)
    if not (state.get("complete") and int(state.get("num_timesteps", 0)) >= total):
        return None
    problem = saved_model_problem(run_dir / "model.zip", run_dir / "vecnormalize.pkl",
                                  normalized)
    if problem:
        print(f"run {run_dir} is marked complete but {problem}; writing its final files "
              "again from its newest intact checkpoint", file=sys.stderr)
        return None
    return int(state["num_timesteps"])
