"""Shared fixtures of the env tests."""

from __future__ import annotations

import pytest

import toe_env


@pytest.fixture(params=toe_env.ANALYTIC_ENV_IDS)
def env_id(request) -> str:
    """Every registered analytic env id."""
    return request.param
