"""Minimal reference implementation of the course's Part 1 models (numpy), faithful to the slides.

Modules, in lecture order:

- :mod:`reference_impl.mass` — mass and centre of mass (§1.1)
- :mod:`reference_impl.newton` — net force, acceleration, momentum, torque, angular momentum (§1.1, §1.5)
- :mod:`reference_impl.stopwatch`, :mod:`reference_impl.dilation`, :mod:`reference_impl.light_clock` — time (§1.1)
- :mod:`reference_impl.kinematics` — constant acceleration, the explosion (§1.2)
- :mod:`reference_impl.particles`, :mod:`reference_impl.simulator` — semi-implicit Euler, bounce, lifecycle (§1.3)
- :mod:`reference_impl.inertia` — moments of inertia, numerical and closed form (§1.5)
- :mod:`reference_impl.rigid2d` — the 2D rigid body and the hovercraft (§1.6)
- :mod:`reference_impl.rigid3d` — a 3D rigid body for torque-free rotation
- :mod:`reference_impl.engine` — answers the harness's requests with the above

A model added later needs no edit here or in the engine: its module answers requests with a function
decorated :func:`answers`, found when the engine is first asked for a model it has no method for.
"""

from collections.abc import Callable, Iterable

#: model → the function of a reference module that answers its requests (see :func:`answers`)
ANSWERS: dict[str, Callable] = {}
#: the entry-point group where a plugin outside this package registers a module of @answers functions
GROUP = "pbm.reference"


def answers(model: str, variants: Iterable[str] = ()) -> Callable[[Callable], Callable]:
    """Register ``fn(engine, request) -> Result`` as the reference's answer to ``model``'s requests.

    The function is called as a ``run_<model>`` method of :class:`reference_impl.engine.ReferenceEngine`
    would be: ``engine`` is the engine asked (``engine.variant`` is the variant after the colon, None for
    plain ``reference``), and ``engine.result(request, values, trajectory=…, wall_s=…, steps=…)`` builds
    the :class:`~pbm.protocol.Result` with the engine's label and version.  ``variants`` names the other
    schemes it computes (a subset of the engine's ``VARIANTS``: ``kinematic``, ``semi_implicit``); the
    engine refuses any other variant for the model instead of answering it under that label.  A module
    of this package is found by itself; a plugin registers its module in the ``pbm.reference`` group::

        # reference_impl/damped_spring.py — the slides' semi-implicit Euler on m·x'' = −k·x − c·x'
        from pbm.protocol import Request, Result, StepTimer
        from reference_impl import answers

        @answers("damped_spring")
        def damped_spring(engine, request: Request) -> Result:
            p, dt = request.params, request.dt
            x, v = float(p["x0"]), float(p["v0"])
            samples, ts, xs = set(request.sample_steps()), [0.0], [x]
            timer = StepTimer()
            with timer:
                for n in range(1, request.steps + 1):
                    v += dt * (-p["k"] * x - p["c"] * v) / p["mass"]  # velocity first …
                    x += dt * v  # … then the position with the new velocity
                    if n in samples:
                        ts.append(n * dt)
                        xs.append(x)
            return engine.result(request, {"final_x": x, "final_v": v}, trajectory={"t": ts, "x": xs},
                                 wall_s=timer.wall_s, steps=request.steps)
    """
    names = frozenset(variants)

    def register(fn: Callable) -> Callable:
        fn.variants = names  # type: ignore[attr-defined]
        ANSWERS[model] = fn
        return fn

    return register
