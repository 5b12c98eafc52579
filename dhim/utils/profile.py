"""Where an iteration's time goes, without making the code path wait for the host.

``SectionTimer(device)`` times named sections: ``with timer("ppo_update"): ...``. On CUDA each
section records a pair of CUDA events on the current stream (no host sync when recorded; the
simulator makes torch's stream wait for its warp stream, so events around ``env.step`` cover the
physics too); ``summary()`` synchronizes once and sums the elapsed times per name. On the CPU
it is wall clock (``time.perf_counter``), which there is the same thing, since nothing runs
asynchronously; ``clock`` says which.

``NULL_TIMER`` is the do-nothing timer code paths hold by default (DHPPO.timer).
``wrap(obj, method, section)`` times every call of a bound method (an instance attribute shadows
the class's; ``unwrap_all`` takes them off), for the runner-level parts (act, env.step, ...).
"""

from __future__ import annotations

import contextlib
import functools
import os
import platform
import time
from collections import defaultdict

import torch


def machine_name(device: str) -> str:
    """The card or the CPU a run is on, for its provenance."""
    if str(device).startswith("cuda"):
        return torch.cuda.get_device_name(torch.device(device))
    return f"cpu: {platform.processor() or platform.machine()}, {os.cpu_count()} cores"


class _NullTimer:
    enabled = False

    @contextlib.contextmanager
    def __call__(self, name: str):
        yield


NULL_TIMER = _NullTimer()


class SectionTimer:
    enabled = True

    def __init__(self, device: str | torch.device) -> None:
        self.cuda = str(device).startswith("cuda")
        self.clock = "cuda_events" if self.cuda else "cpu_wall_clock"
        self._pending: list[tuple[str, object, object]] = []  # (name, start, end)
        self._wrapped: list[tuple[object, str]] = []
        self.reset()

    def reset(self) -> None:
        self._pending.clear()
        self.total_s: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)

    @contextlib.contextmanager
    def __call__(self, name: str):
        if self.cuda:
            start, end = torch.cuda.Event(enable_timing=True), torch.cuda.Event(enable_timing=True)
            start.record()
            try:
                yield
            finally:
                end.record()
                self._pending.append((name, start, end))
        else:
            t0 = time.perf_counter()
            try:
                yield
            finally:
                self._pending.append((name, t0, time.perf_counter()))

    def _drain(self) -> None:
        if self.cuda and self._pending:
            self._pending[-1][2].synchronize()  # the latest end: all earlier ones are done too
        for name, start, end in self._pending:
            dt = start.elapsed_time(end) / 1000.0 if self.cuda else end - start
            self.total_s[name] += dt
            self.calls[name] += 1
        self._pending.clear()

    def summary(self, per: int = 1) -> dict[str, dict]:
        """{name: {"s": total seconds / per, "calls": calls / per}} (one host sync on CUDA)."""
        self._drain()
        return {k: {"s": self.total_s[k] / per, "calls": self.calls[k] / per} for k in self.total_s}

    def wrap(self, obj, method: str, section: str | None = None) -> None:
        """Time every call of ``obj.method`` as ``section`` (default: the method's name)."""
        inner = getattr(obj, method)
        name = section or method

        @functools.wraps(inner)
        def timed(*args, **kwargs):
            with self(name):
                return inner(*args, **kwargs)

        setattr(obj, method, timed)
        self._wrapped.append((obj, method))

    def unwrap_all(self) -> None:
        for obj, method in reversed(self._wrapped):
            delattr(obj, method)
        self._wrapped.clear()
