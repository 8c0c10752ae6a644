"""The slides' simulator lifecycle (§1.3, ``CSimulator``).

``start()`` calls ``init()`` and sets running; ``stop()`` clears running and calls ``clean()``;
``actions(dt, t)`` calls ``do_before_simulation``, ``do_simulation`` and ``do_after_simulation`` while
running, then ``visualize()`` in any case.  ``pause()`` and ``resume()`` are hooks (empty on the slides;
the StopWatch is what stops time).
"""

from __future__ import annotations


class Simulator:
    def __init__(self) -> None:
        self.running = False

    # hooks, overridden by concrete simulators
    def init(self) -> None: ...
    def clean(self) -> None: ...
    def do_before_simulation(self, dt: float, current_time: float) -> None: ...
    def do_simulation(self, dt: float, current_time: float) -> None: ...
    def do_after_simulation(self, dt: float, current_time: float) -> None: ...
    def visualize(self) -> None: ...
    def pause(self) -> None: ...
    def resume(self) -> None: ...

    def start(self) -> None:
        self.init()
        self.running = True

    def stop(self) -> None:
        self.running = False
        self.clean()

    def actions(self, dt: float, current_time: float) -> None:
        if self.running:
            self.do_before_simulation(dt, current_time)
            self.do_simulation(dt, current_time)
            self.do_after_simulation(dt, current_time)
        self.visualize()
