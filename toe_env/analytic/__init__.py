"""The analytic 3D point-mass walker with toe and lateral arch (``docs/model.md``).

This subpackage knows nothing of Gymnasium. Main entry points:

- :class:`AnalyticWalkerParams`, :class:`FootHeights` -- validated parameters (SI units);
- :class:`AnalyticWalker` -- the compiled hybrid simulator (step-to-step map, events, trajectory);
- :mod:`toe_env.analytic.reference` -- the accurate scipy (DOP853) reference path;
- :mod:`toe_env.analytic.gait` -- periodic gaits (Newton) and Floquet multipliers;
- :mod:`toe_env.analytic.derive` -- the symbolic derivation the runtime code is generated from.

The simulator's names are loaded on first use, so that ``python -m
toe_env.analytic.derive`` can regenerate the code even when the generated file is stale.
"""

from .params import (
    NO_TOE,
    PAPER_INITIAL_STATE,
    PAPER_SLOPE,
    PAPER_TOE,
    PAPER_TOE_HEIGHT,
    STATE_NAMES,
    STATE_UNITS,
    AnalyticWalkerParams,
    FootHeights,
    ParameterError,
    toe_height_from_lsx,
    validate_state,
)

_SIMULATOR_NAMES = ("Event", "AnalyticStepResult", "Trajectory", "Walk", "AnalyticWalker")


def __getattr__(name):
    if name in _SIMULATOR_NAMES:
        from . import simulator
        return getattr(simulator, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "NO_TOE", "PAPER_INITIAL_STATE", "PAPER_SLOPE", "PAPER_TOE", "PAPER_TOE_HEIGHT",
    "STATE_NAMES", "STATE_UNITS", "FootHeights", "ParameterError", "AnalyticWalkerParams",
    "toe_height_from_lsx", "validate_state", *_SIMULATOR_NAMES,
]
