"""Agents for the toe_env walkers: SB3 training, hand-tuned fixed heights, evaluation.

Kept apart from the environments: nothing in :mod:`toe_env` imports this package except
the command-line front end, lazily.
"""
