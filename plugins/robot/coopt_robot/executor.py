"""The executors of the rigid batches: the core's (kept here so that existing imports keep working)."""

from coopt_core.executor import Executor, InlineExecutor, ProcessExecutor, free_cores, make_executor

__all__ = ["Executor", "InlineExecutor", "ProcessExecutor", "free_cores", "make_executor"]
