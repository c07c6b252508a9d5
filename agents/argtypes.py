"""argparse ``type=`` helpers: every numeric flag of the agents' subcommands is checked
here, in the parser, so bad input ends in argparse's one-line usage error (exit 2)
before anything is built or trained.

Each helper returns the parsed value or raises :class:`argparse.ArgumentTypeError`, whose
message argparse prints after the flag's name. The generic ones (``int_in``, ``float_in``,
...) are :mod:`toe_env.cli_types`', shared with the analysis CLI; here are the agents'
own (``training_seed``, ``comma_list``).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

from toe_env.cli_types import int_in

from .conditions import check_training_seed

#: Largest seed accepted: NumPy's legacy seeding (which SB3 uses) takes seeds below 2**32,
#: and the vector env adds up to ``n_envs - 1`` to it.
MAX_SEED = 2**31 - 1

#: An integer ``>= 1`` / ``>= 0`` (:func:`toe_env.cli_types.int_in`, the project's one
#: integer check, which the analysis CLI uses too).
positive_int = int_in(1)
nonneg_int = int_in(0)


def training_seed(text: str) -> int:
    """A seed for training: in ``[0, MAX_SEED]`` and outside the evaluation and tuning
    seed ranges (:func:`agents.conditions.check_training_seed`)."""
    v = int_in(0, MAX_SEED)(text)
    try:
        check_training_seed(v)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return v


def comma_list(known: tuple[str, ...] | list[str]) -> Callable[[str], list[str]]:
    """A non-empty comma-separated list of names from ``known`` (``"ppo,sac"``)."""
    def parse(text: str) -> list[str]:
        names = [a.strip() for a in text.split(",") if a.strip()]
        if not names:
            raise argparse.ArgumentTypeError(f"needs at least one of {', '.join(known)}")
        bad = [a for a in names if a not in known]
        if bad:
            raise argparse.ArgumentTypeError(f"unknown {', '.join(map(repr, bad))}; "
                                             f"known: {', '.join(known)}")
        return list(dict.fromkeys(names))

    parse.__name__ = "comma_list"
    return parse
