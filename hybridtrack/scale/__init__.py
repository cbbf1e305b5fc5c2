"""Scale: the executors that run a bench's, a campaign's or a fault campaign's tasks (docs/scale.md)."""

from hybridtrack.scale.executor import (
    EXECUTORS,
    ExecutorError,
    LocalExecutor,
    RayExecutor,
    check_executor,
    error_text,
    make_executor,
)

__all__ = ["EXECUTORS", "ExecutorError", "LocalExecutor", "RayExecutor", "check_executor", "error_text",
           "make_executor"]
