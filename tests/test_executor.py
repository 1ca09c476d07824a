"""Executors: process workers answer in order, errors come back as CooptErrors, inline is equivalent."""

from __future__ import annotations

import os

import pytest

from coopt_core.batch import split
from coopt_core.errors import ConfigError, CooptError
from coopt_core.executor import InlineExecutor, ProcessExecutor, executor_for, free_cores


class Counter:
    def __init__(self, start: int) -> None:
        self.value = start

    def add(self, k: int) -> tuple[int, int]:
        self.value += k
        return self.value, os.getpid()

    def fail(self) -> None:
        raise ValueError("boom")

    def close(self) -> None:
        self.value = -1


class Broken:
    def __init__(self) -> None:
        raise RuntimeError("cannot build")


class CounterFactory:
    def __init__(self, start: int) -> None:
        self.start = start

    def __call__(self) -> Counter:
        return Counter(self.start)


@pytest.mark.parametrize("executor", [InlineExecutor(), ProcessExecutor()])
def test_broadcast_calls_keep_order_and_state(executor) -> None:
    executor.start([CounterFactory(0), CounterFactory(100)])
    try:
        assert executor.num_workers == 2
        out = executor.call("add", [(1,), (2,)])
        assert [v for v, _ in out] == [1, 102]
        out = executor.call("add", [(1,), (2,)])
        assert [v for v, _ in out] == [2, 104]
        assert executor.call_one(1, "add", (10,))[0] == 114
        pids = {pid for _, pid in out}
        if isinstance(executor, ProcessExecutor):
            assert len(pids) == 2 and os.getpid() not in pids
        else:
            assert pids == {os.getpid()}
        with pytest.raises(Exception, match="boom"):
            executor.call("fail", [(), ()])
    finally:
        executor.close()


def test_worker_that_cannot_start_reports_a_coopt_error() -> None:
    ex = ProcessExecutor()
    with pytest.raises(CooptError, match="cannot build"):
        ex.start([Broken])
    ex.close()


def test_split_and_free_cores() -> None:
    parts = [(s.start, s.stop) for s in split(5, 2)]
    assert parts[0][0] == 0 and parts[-1][1] == 5 and parts[0][1] == parts[1][0] and len(parts) == 2
    assert len(split(3, 8)) == 3
    assert 1 <= free_cores() <= len(os.sched_getaffinity(0))
    with pytest.raises(CooptError, match="Did you mean 'process'"):
        executor_for("proces")
    assert isinstance(executor_for("process"), ProcessExecutor)
    with pytest.raises(ConfigError):
        ProcessExecutor(start_method="teleport")
