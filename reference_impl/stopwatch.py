"""The slides' StopWatch (§1.1), with an injectable clock so tests are deterministic.

Readings are in microseconds, as on the slides.  Semantics:

- ``start()`` starts (or restarts) the watch; ``stop()`` stops it and freezes the readings;
- ``pause()`` / ``resume()`` suspend counting: paused time is excluded from the total and from dt;
- ``get_elapsed_time()`` is the slides' ``getElapsedTime``: the time between the last start and the
  last stop (or now, while running), pauses included, µs;
- ``get_total_elapsed_time()`` is the running time since the last start, pauses excluded, µs;
- ``check_and_compute_dt()`` is the running time since the previous call (or since start), µs:
  the per-frame dt of ``main.cpp``; it is 0 while paused or stopped.
"""

from __future__ import annotations

import time
from collections.abc import Callable

Clock = Callable[[], float]  # returns seconds from an arbitrary origin, monotonic


class StopWatch:
    def __init__(self, clock: Clock = time.perf_counter) -> None:
        self._clock = clock
        self._running = False
        self._paused = False
        self._start = self._end = 0.0
        self._paused_total = 0.0  # s of pause since the last start
        self._pause_start = 0.0
        self._last_check = 0.0  # running time (s) at the last check_and_compute_dt

    # -- state ------------------------------------------------------------------------------
    def is_running(self) -> bool:
        """The slides' ``bRunning()``: started and not stopped (a paused watch is still running)."""
        return self._running

    def is_paused(self) -> bool:
        return self._paused

    # -- events -----------------------------------------------------------------------------
    def start(self) -> None:
        self._start = self._end = self._clock()
        self._running, self._paused = True, False
        self._paused_total = 0.0
        self._last_check = 0.0

    def stop(self) -> None:
        if not self._running:
            return
        now = self._clock()
        if self._paused:
            self._paused_total += now - self._pause_start
            self._paused = False
        self._end = now
        self._running = False

    def pause(self) -> None:
        if self._running and not self._paused:
            self._paused, self._pause_start = True, self._clock()

    def resume(self) -> None:
        if self._running and self._paused:
            self._paused_total += self._clock() - self._pause_start
            self._paused = False

    # -- readings (µs) ----------------------------------------------------------------------
    def _running_time_s(self) -> float:
        if not self._running:
            return self._end - self._start - self._paused_total
        now = self._pause_start if self._paused else self._clock()
        return now - self._start - self._paused_total

    def get_elapsed_time(self) -> float:
        end = self._clock() if self._running else self._end
        return (end - self._start) * 1e6

    def get_total_elapsed_time(self) -> float:
        return self._running_time_s() * 1e6

    def check_and_compute_dt(self) -> float:
        now = self._running_time_s()
        dt, self._last_check = now - self._last_check, now
        return dt * 1e6


def replay(events: list[dict]) -> dict[str, list[float]]:
    """Run a StopWatch on a scripted clock.

    ``events`` is a list of ``{"t": seconds, "event": "start"|"stop"|"pause"|"resume"|"frame"}``.
    Returns, for every ``frame`` event, the per-frame dt and the total elapsed time (µs), and the
    final ``get_elapsed_time`` (µs).
    """
    now = [0.0]
    watch = StopWatch(clock=lambda: now[0])
    dts, totals = [], []
    for ev in events:
        now[0] = float(ev["t"])
        kind = ev["event"]
        if kind == "frame":
            dts.append(watch.check_and_compute_dt())
            totals.append(watch.get_total_elapsed_time())
        elif kind in ("start", "stop", "pause", "resume"):
            getattr(watch, kind)()
        else:
            raise ValueError(f"unknown stopwatch event {kind!r}")
    return {"frame_dt_us": dts, "total_elapsed_us": totals, "elapsed_us": watch.get_elapsed_time()}
