"""The course's StopWatch (§1.1; §1.3 ``main.cpp``'s per-frame dt), driven by a scripted clock.

The semantics are the course's ``CStopWatch`` class, whose ``checkAndComputeDT`` main.cpp calls:

- ``start`` is ignored while started; otherwise it sets the start time and the last-check time to now;
- ``pause`` is ignored unless started and not paused; it records the pause time;
- ``resume`` is ignored unless paused; it moves the start time and the last-check time forward by the
  length of the pause;
- ``stop`` is ignored unless started; it resumes first if paused, then records the end time;
- ``checkAndComputeDT`` returns 0 when not started or when paused, and then leaves the last-check time
  alone; otherwise it returns now − last check and sets the last check to now.  So the running time
  before a pause arrives with the first frame after the resume;
- the total elapsed time (start to now, to the pause, or to the end) excludes pauses, since a resume
  moves the start forward.

Truth: those rules in exact Fractions of the decimal clock readings, in µs.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from pbm import mutation
from pbm.model import DocExample, Metric, ModelSpec, ParamSpec, Shape, Tolerance, Truth, TruthCheck
from pbm.protocol import Request

from .common import NAN, list_err

EVENTS = ("start", "stop", "pause", "resume", "frame")

#: clock readings are exact to 1e-9 s in double precision near 1e4 s; 1 ns = 1e-3 µs
TOLERANCE_US = 1e-3
WHY = "clock readings are exact to 1e-9 s in double precision near 1e4 s; 1 ns = 1e-3 µs"
READINGS_US = 1e10  # the clock readings the tolerance allows for rounding: 1e4 s, in µs (450 ulps of them)


def replay(events: list[dict], zero: Any = 0.0, time: Any = float, scale: Any = 1e6) -> dict[str, Any]:
    """The CStopWatch rules (module docstring) on a scripted clock: per frame ``checkAndComputeDT`` and the
    total elapsed time, and the elapsed time after the last event, all ×``scale`` (µs).  ``time`` turns a
    reading into a number: ``float`` for a double-precision watch, a Fraction for the exact truth."""
    started = paused = False
    start = end = last = pause_at = now = zero
    dts, totals = [], []

    def elapsed() -> Any:
        if not started:
            return end - start
        return (pause_at if paused else now) - start

    for ev in events:
        now = time(ev["t"])
        kind = ev["event"]
        if kind == "start" and not started:
            started, paused, start, last = True, False, now, now
        elif kind == "pause" and started and not paused:
            paused, pause_at = True, now
        elif kind == "resume" and paused:
            start, last, paused = start + (now - pause_at), last + (now - pause_at), False
        elif kind == "stop" and started:
            if paused:
                start, last, paused = start + (now - pause_at), last + (now - pause_at), False
            end, started = now, False
        elif kind == "frame":
            if started and not paused:
                dts.append((now - last) * scale)
                last = now
            else:
                dts.append(zero)
            totals.append(elapsed() * scale)
    return {"frame_dt_us": dts, "total_elapsed_us": totals, "elapsed_us": elapsed() * scale}


def stopwatch_truth(req: Request) -> Truth:
    """The CStopWatch rules in exact Fractions of the decimal clock readings, rounded once to µs doubles."""
    exact = replay(req.params["events"], zero=Fraction(0), time=lambda t: Fraction(str(t)), scale=10**6)
    values = {"frame_dt_us": [float(x) for x in exact["frame_dt_us"]],
              "total_elapsed_us": [float(x) for x in exact["total_elapsed_us"]],
              "elapsed_us": float(exact["elapsed_us"])}
    return Truth(values=values, tolerances={m: Tolerance.of_rounding(TOLERANCE_US, READINGS_US, WHY) for m in
                                            ("frame_dt_error_max", "total_elapsed_error_max", "elapsed_error")})


def _elapsed_error(i) -> float:
    return abs(float(i.values.get("elapsed_us", NAN)) - i.truth.values["elapsed_us"])


class Stopwatch(ModelSpec):
    name = "stopwatch"
    title = "Time: the StopWatch (§1.1)"
    lecture = "1.1"
    order = 1
    params = {
        "events": ParamSpec("s", "clock readings (s) and the event at each: start, stop, pause, resume, frame"),
    }
    values = {"frame_dt_us": Shape(("frames",), "us", "checkAndComputeDT at each frame event"),
              "total_elapsed_us": Shape(("frames",), "us", "elapsed time (pauses excluded) at each frame event"),
              "elapsed_us": Shape((), "us", "the elapsed time after the last event, pauses excluded")}
    truths = {"stopwatch": stopwatch_truth}
    truth_checks = {"stopwatch": TruthCheck(
        "tests/test_model_specs_static.py::test_stopwatch_truth_against_counting_ticks",
        "counting the clock's ticks of a random script in integers")}
    # scored separately, so one convention costs only its own part
    metrics = (
        Metric("frame_dt_error_max", "us", "max abs error of checkAndComputeDT over the frames",
               lambda i: list_err(i.values.get("frame_dt_us"), i.truth.values["frame_dt_us"]),
               value_keys=("frame_dt_us",)),
        Metric("total_elapsed_error_max", "us", "max abs error of the elapsed time over the frames",
               lambda i: list_err(i.values.get("total_elapsed_us"), i.truth.values["total_elapsed_us"]),
               value_keys=("total_elapsed_us",)),
        Metric("elapsed_error", "us", "abs error of the elapsed time after the last event", _elapsed_error,
               value_keys=("elapsed_us",)),
    )
    primary = None
    engine_note = "not a physics-engine model: the StopWatch is clock bookkeeping"
    # -- mistake operators (pbm.mutation) --
    sites = (
        mutation.choice("watch.pause", "the pause", "between pause() and resume() time does not advance:"
                        " checkAndComputeDT is 0 while paused, and resume() moves the start and the last check"
                        " forward by the pause",
                        ("ignored", "with paused time counted (pause() and resume() changing nothing)"),
                        ("not_moved", ("with resume() not moving the start and the last check forward (the pause"
                                      " comes back in the next frame's dt and in the elapsed time)")),
                        ("start_only", ("with resume() moving the start forward but not the last check (the pause"
                                       " comes back in the next frame's dt)")),
                        ("check_only", ("with resume() moving the last check forward but not the start (the pause"
                                       " is counted in the elapsed time)"))),
        mutation.choice("watch.frame", "the frame dt", "checkAndComputeDT returns 0 while paused and leaves its last"
                        " check alone, so the time before a pause arrives with the first frame after resume()",
                        ("running", ("with the other convention: each frame's dt is the running time since the"
                                    " previous frame, so the slice before a pause arrives in the paused frame"))),
        mutation.choice("watch.stop", "stop() while paused", "stop() resumes first if paused, then records the end",
                        ("no_resume", "with stop() while paused not resuming first (the pause is counted)")),
        mutation.choice("watch.start", "start() while running", "start() is ignored while the watch runs",
                        ("restart", "with start() restarting a running watch"),
                        ("kept", "with start() after stop() keeping the old start (the elapsed time never reset)")),
        mutation.choice("watch.last_check", "the last check", "checkAndComputeDT returns now − the last check,"
                        " then sets the last check to now", ("never_updated", ("with the last check never set to now"
                                                                               " (each dt runs from the start or the"
                                                                               " last resume)"))),
        mutation.choice("watch.elapsed", "the elapsed time after stop()", "once stopped, the elapsed time runs from"
                        " the start to the stop", ("now", "with the elapsed time measured to now even after stop()")),
        mutation.choice("watch.paused_elapsed", "the elapsed time while paused", "while paused, getElapsedTime runs"
                        " from the start to the pause time", ("now", ("with the clock read now instead of at the pause"
                                                                     " (the paused time counted until resume())"))),
        mutation.choice("watch.paused_dt", "the frame dt while paused", "checkAndComputeDT is 0 while paused and"
                        " leaves its last check alone", ("counted", ("with checkAndComputeDT measuring the time since"
                                                                    " the last check while paused")),
                        ("repeat", "with checkAndComputeDT repeating the last frame's dt while paused")),
    )
    example = DocExample("stopwatch", None, None)
    doc = """\
### `stopwatch` — the StopWatch's semantics (§1.1)

params: `events`, a list of `{"t": clock reading in s, "event": "start" | "stop" | "pause" | "resume" | "frame"}`
in time order. Drive the course's `CStopWatch` (the class behind main.cpp's `checkAndComputeDT`) with that
scripted clock:

- `start` is ignored while started; otherwise it sets the start time and the last-check time to now;
- `pause` is ignored unless started and not paused; it records the pause time;
- `resume` is ignored unless paused; it moves the start time and the last-check time forward by the
  length of the pause;
- `stop` is ignored unless started; it resumes first if paused, then records the end time;
- at every `frame` event record `frame_dt_us` = `checkAndComputeDT`: 0 when not started or when paused
  (the last-check time is then left alone), otherwise now − last check, after which the last check is now
  — so the time before a pause arrives with the first frame after the resume — and `total_elapsed_us`,
  the elapsed time excluding pauses: now (or the pause time while paused, or the end time once stopped)
  − the start time, both in **microseconds**;
- `elapsed_us` = the same elapsed time after the last event, µs.

Frame dt, total elapsed and elapsed are scored separately.
"""

    def validate(self, params: dict[str, Any]) -> None:
        for i, ev in enumerate(params["events"]):
            if not isinstance(ev, dict) or ev.get("event") not in EVENTS or "t" not in ev:
                raise ValueError(f"events[{i}] must be {{t = seconds, event = one of {', '.join(EVENTS)}}},"
                                 f" got {ev!r}")

    def sizes(self, request: Request) -> dict[str, int]:
        return {**super().sizes(request),
                "frames": sum(1 for ev in request.params["events"] if ev.get("event") == "frame")}


SPEC = Stopwatch()
