"""The ``toe-walker`` command line.

Sub-commands are contributed by the layers that own them; each module exposes
``register(subparsers)`` that adds its parsers with ``set_defaults(func=...)``, where
``func(args) -> int`` is the exit code:

- :mod:`toe_env.analytic.cli` -- ``simulate`` (also ``--model bullet``) and ``gait``;
- :mod:`toe_env.analysis_cli` -- ``analyze`` (gait maps), when present;
- :mod:`agents.cli` -- ``train``, ``tune-heights``, ``evaluate``, ``compare``.

Modules are imported lazily by name so that a missing optional part gives a clear error
for its own commands only. A module may also list, in ``TOOLS`` (module name -> one line),
its tools that run as ``python -m MODULE`` rather than as subcommands; the help's epilog
names each with its command.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import textwrap

from . import __version__
from .cli_types import CLIParser

_COMMAND_MODULES = ("toe_env.analytic.cli", "toe_env.analysis_cli", "agents.cli", "agents.docs_pages")


_DESCRIPTION = ("Passive dynamic walkers stabilised by unactuated toes and lateral arches: "
                "simulate, find gaits, analyse gait maps, train and compare agents. "
                "`toe-walker COMMAND --help` documents each command's flags with their "
                "units and defaults.")


def _tools_epilog(tools: dict[str, str]) -> str:
    """The help's list of the ``python -m`` tools (module -> one line), or ``""``."""
    if not tools:
        return ""
    width = max(len(f"python -m {m}") for m in tools)
    return "\n".join(["tools that are not subcommands (each takes --help):"]
                     + [f"  {'python -m ' + m:<{width}}  {line}" for m, line in tools.items()])


def build_parser() -> argparse.ArgumentParser:
    parser = CLIParser(
        prog="toe-walker", description=textwrap.fill(_DESCRIPTION, 88),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"toe_env {__version__}",
                        help="print the toe_env version and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND",
                                help="one of the commands below (required)")
    sub.required = True
    tools: dict[str, str] = {}
    for name in _COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue  # that part is not installed / not written yet
            raise
        module.register(sub)
        tools.update(getattr(module, "TOOLS", {}))
    parser.epilog = _tools_epilog(tools)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into a reader that stopped (head, less)
        sys.stdout = open(os.devnull, "w")
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
