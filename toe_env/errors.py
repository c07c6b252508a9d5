"""The error both walker models raise for bad parameters and states."""

from __future__ import annotations


class ParameterError(ValueError):
    """A parameter or a state is NaN, infinite, of the wrong type or outside its
    documented range; the message names it."""


__all__ = ["ParameterError"]
