"""The executor of the agents' independent jobs (training runs, evaluation shards, the
hand-tuning grid): :mod:`toe_env.executor`, which the analysis grids of ``toe_env`` share.

It lives in ``toe_env`` because ``toe_env`` must not import ``agents``; this module keeps
the agents' imports short (``from .executor import make_executor``) and is the same code.
"""

from toe_env.executor import (
    RAY_INSTALL,
    ExecutorError,
    LocalExecutor,
    RayExecutor,
    SerialExecutor,
    add_executor_flags,
    available_cores,
    check_workers,
    make_executor,
    one_torch_thread,
    run_job,
)

__all__ = ["RAY_INSTALL", "ExecutorError", "LocalExecutor", "RayExecutor", "SerialExecutor",
           "add_executor_flags", "available_cores", "check_workers", "make_executor",
           "one_torch_thread", "run_job"]
