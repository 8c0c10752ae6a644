"""The course's StopWatch (§1.1; the ``CStopWatch`` class behind main.cpp's ``checkAndComputeDT``), with an
injectable clock so tests are deterministic.

Readings are in microseconds, as on the slides.  Semantics, exactly as the course's class:

- ``start()`` is ignored while started; otherwise it sets the start time and the last-check time to now;
- ``pause()`` is ignored unless started and not paused; it records the pause time;
- ``resume()`` is ignored unless paused; it moves the start time and the last-check time forward by the
  length of the pause;
- ``stop()`` is ignored unless started; it resumes first if paused, then records the end time;
- ``check_and_compute_dt()`` returns 0 when not started or when paused, and then leaves the last-check time
  alone; otherwise it returns now − last check and sets the last check to now (so the time before a pause
  arrives with the first frame after the resume);
- ``get_elapsed_time()`` is the slides' ``getElapsedTime``: the end (or now while running, or the pause
  time while paused) minus the start — pauses excluded, since resume moves the start forward.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from pbm import mutation

Clock = Callable[[], float]  # returns seconds from an arbitrary origin, monotonic


class StopWatch:
    def __init__(self, clock: Clock = time.perf_counter) -> None:
        self._clock = clock
        self._started = False
        self._paused = False
        self._start = self._end = 0.0  # s
        self._pause_at = 0.0  # s
        self._last_check = 0.0  # s
        # the mistake operators' sites (pbm.mutation): pauses ignored, resume() moving nothing forward,
        # stop() while paused without resuming first, start() restarting a running watch
        self._pauses = mutation.variant("watch.pause")  # None, "ignored", "not_moved"
        self._stop_paused = mutation.variant("watch.stop")  # None, "no_resume"
        self._restart = mutation.variant("watch.start")  # None, "restart", "kept"
        self._to_now = mutation.variant("watch.elapsed") == "now"
        self._paused_now = mutation.variant("watch.paused_elapsed") == "now"
        self._stale_check = mutation.variant("watch.last_check") == "never_updated"
        self._ever_started = False
        self._paused_dt = mutation.variant("watch.paused_dt")  # None, "counted", "repeat"
        self._last_dt = 0.0

    # -- state ------------------------------------------------------------------------------
    def is_running(self) -> bool:
        """Started and not stopped (a paused watch is still started)."""
        return self._started

    def is_paused(self) -> bool:
        return self._paused

    # -- events -----------------------------------------------------------------------------
    def start(self) -> None:
        if self._started and self._restart != "restart":
            return
        now = self._clock()
        if not (self._restart == "kept" and self._ever_started):
            self._start = now
        self._last_check = now
        self._started, self._paused, self._ever_started = True, False, True

    def pause(self) -> None:
        if self._started and not self._paused and self._pauses != "ignored":
            self._paused, self._pause_at = True, self._clock()

    def resume(self) -> None:
        if not self._paused:
            return
        length = self._clock() - self._pause_at
        if self._pauses not in ("not_moved", "check_only"):
            self._start += length
        if self._pauses not in ("not_moved", "start_only"):
            self._last_check += length
        self._paused = False

    def stop(self) -> None:
        if not self._started:
            return
        if self._paused and self._stop_paused is None:
            self.resume()
        self._paused = False
        self._end = self._clock()
        self._started = False

    # -- readings (µs) ----------------------------------------------------------------------
    def get_elapsed_time(self) -> float:
        if not self._started:
            end = self._clock() if self._to_now else self._end
        else:
            end = self._pause_at if self._paused and not self._paused_now else self._clock()
        return (end - self._start) * 1e6

    def check_and_compute_dt(self) -> float:
        if self._paused and self._paused_dt == "repeat":
            return self._last_dt
        if not self._started or (self._paused and not self._paused_dt):
            return 0.0
        now = self._clock()
        dt = now - self._last_check
        if not self._stale_check:
            self._last_check = now
        self._last_dt = dt * 1e6
        return dt * 1e6


def replay(events: list[dict]) -> dict[str, list[float] | float]:
    """Run a StopWatch on a scripted clock.

    ``events`` is a list of ``{"t": seconds, "event": "start"|"stop"|"pause"|"resume"|"frame"}``.
    Returns, for every ``frame`` event, ``check_and_compute_dt`` and ``get_elapsed_time`` (µs), and
    ``get_elapsed_time`` after the last event (µs).
    """
    now = [0.0]
    watch = StopWatch(clock=lambda: now[0])
    running = mutation.variant("watch.frame") == "running"  # (a mistake operator: the other convention)
    dts, totals, since = [], [], 0.0
    for ev in events:
        now[0] = float(ev["t"])
        kind = ev["event"]
        if kind == "frame":
            dt = watch.check_and_compute_dt()
            totals.append(watch.get_elapsed_time())
            if running:  # each frame's dt: the elapsed time since the previous frame, from each (real) start
                dt, since = totals[-1] - since, totals[-1]
            dts.append(dt)
        elif kind in ("start", "stop", "pause", "resume"):
            if kind == "start" and not watch.is_running():
                since = 0.0
            getattr(watch, kind)()
        else:
            raise ValueError(f"unknown stopwatch event {kind!r}")
    return {"frame_dt_us": dts, "total_elapsed_us": totals, "elapsed_us": watch.get_elapsed_time()}
