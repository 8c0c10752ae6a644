"""The reference implementation as a harness engine: answers every :class:`~pbm.protocol.Request`
with the models of this package, exactly as the slides compute them.

The lecture's models have a ``run_<model>`` method here; a model added later is answered by the function
its module registers with :func:`reference_impl.answers` (every module of the package, and every module a
plugin registers in the ``pbm.reference`` entry-point group, is imported the first time the engine is
asked for a model it has no method for).  Each method or function says which variants (other schemes of
the slides) it computes; any other variant is refused for that model, never answered under its label.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable
from functools import cache, partial
from importlib.metadata import entry_points
from types import MethodType

import numpy as np

from pbm import __version__, mutation
from pbm.errors import origin
from pbm.model import source_of
from pbm.protocol import Implementation, Request, Result, StepTimer

from . import ANSWERS, GROUP, dilation, inertia, kinematics, light_clock, mass, newton, stopwatch
from .particles import ParticleSystem
from .rigid2d import Hovercraft, fly, schedule_at_step, thrusters_from
from .rigid3d import RigidBody3D, quaternion_from_matrix, quaternions_from_matrices
from .simulator import Simulator


def vec3(xy) -> list[float]:
    """A planar vector (x, y) as (x, y, 0)."""
    return [float(xy[0]), float(xy[1]), 0.0]


class _SystemSimulator(Simulator):
    """A :class:`Simulator` whose do_simulation steps a particle system (the slides' CDynamicSimulator)."""

    def __init__(self, system: ParticleSystem) -> None:
        super().__init__()
        self.system = system

    def do_simulation(self, dt: float, current_time: float) -> None:
        self.system.step(dt)


def recorded_at(request: Request) -> dict[int, int]:
    """step k → the sample it is recorded as: the state after step k is the sample k (the protocol), or the
    sample k + 1 where a mistake operator records each sample before its step (pbm.mutation)."""
    before = mutation.variant("run.sample") == "before_step"
    return {(k - 1 if before else k): k for k in request.sample_steps()[1:]}


def computes(*variants: str) -> Callable[[Callable], Callable]:
    """Mark a ``run_<model>`` method with the variants (other schemes) it computes besides its plain one."""
    def mark(fn: Callable) -> Callable:
        fn.variants = frozenset(variants)  # type: ignore[attr-defined]
        return fn

    return mark


@cache
def _registered() -> dict[str, str]:
    """Import every module of the package and every module registered in ``pbm.reference`` once, so each
    @answers function is in ANSWERS; returns the modules that failed to import (name → why, file and line)."""
    import reference_impl

    loaders = {f"reference_impl.{info.name}": partial(importlib.import_module, f"reference_impl.{info.name}")
               for info in pkgutil.iter_modules(reference_impl.__path__)}
    loaders.update({f"{GROUP} entry {ep.name} ({ep.value})": ep.load for ep in entry_points(group=GROUP)})
    failed = {}
    for name, load in loaders.items():
        try:
            load()
        except Exception as exc:  # noqa: BLE001 - one broken module never takes the other models down
            failed[name] = f"{type(exc).__name__}: {exc} (at {origin(exc)})"
    return failed


class ReferenceEngine(Implementation):
    """The slides' models.  Where the slides present two schemes for a model, the plain name computes the
    one the slides use for it — semi-implicit Euler for a particle (§1.3), the kinematic closed form for
    the explosion (§1.2, ``CParticle::simulate``) — and a variant computes the other, so grading can accept
    either: ``reference:kinematic`` (the closed form, for the particle and the explosion) and
    ``reference:semi_implicit`` (stepped, for the particle models and the rigid bodies).  Each method says
    which variants it computes (:func:`computes`); any other is refused for its model, never answered under
    its label.  The variants are not engines of their own in the report."""

    name = "reference"
    VARIANTS = ["kinematic", "semi_implicit"]
    HIDDEN_VARIANTS = frozenset(VARIANTS)

    def version(self) -> str:
        return f"pbm-harness {__version__} (numpy {np.__version__})"

    def _answer(self, model: str) -> Callable | None:
        """The method or @answers function that computes ``model`` (None if there is none)."""
        method = getattr(self, f"run_{model}", None)
        if method is None:
            _registered()
            fn = ANSWERS.get(model)
            return None if fn is None else MethodType(fn, self)
        return method

    def supports(self, model: str, scenario: str | None = None) -> str | None:
        answer = self._answer(model)
        if answer is None:
            failed = "; ".join(f"{m} failed to import: {why}" for m, why in _registered().items())
            return (f"{self.label} does not implement the {model} model: add a function decorated"
                    f' @reference_impl.answers("{model}") in reference_impl/{model}.py (a plugin: in a module'
                    f" it registers in the {GROUP} entry-point group)" + (f" ({failed})" if failed else ""))
        declared = getattr(answer, "variants", frozenset())
        if self.variant is not None and self.variant not in declared:
            others = ", ".join(f"{self.name}:{v}" for v in sorted(declared)) or "none"
            return (f"{self.label}: the reference has no {self.variant} scheme of the {model} model (its variants"
                    f" for it: {others}; {source_of(answer)}): run it as {self.name}, or compute that scheme"
                    " and declare it there")
        return None

    def run(self, request: Request) -> Result:
        why = self.supports(request.model, request.scenario)
        if why is not None:
            return super().run(request)  # raises Unsupported with the reason
        return self._answer(request.model)(request)

    # -- particles --------------------------------------------------------------------------
    def _run_system(self, request: Request, system: ParticleSystem) -> tuple[dict, float]:
        """Step through the lifecycle, recording the mean state at the sample steps; returns
        (trajectory, wall seconds of stepping)."""
        sim = _SystemSimulator(system)
        sim.start()
        dt, recorded = request.dt, recorded_at(request)
        ts, xs, vs = [0.0], [system.x.mean(axis=0).copy()], [system.v.mean(axis=0).copy()]
        timer = StepTimer()
        with timer:
            done = 0
            for target in sorted(recorded):
                for k in range(done, target):
                    sim.actions(dt, k * dt)
                done = target
                ts.append(recorded[target] * dt)
                xs.append(system.x.mean(axis=0).copy())
                vs.append(system.v.mean(axis=0).copy())
            for k in range(done, request.steps):
                sim.actions(dt, k * dt)
        sim.stop()
        return {"t": ts, "position": xs, "velocity": vs}, timer.wall_s

    def _kinematic(self, request: Request, x0, v0) -> tuple[dict, np.ndarray, np.ndarray, float]:
        """The slides' §1.2 closed form s(t) = s₀ + v₀t + ½gt², v(t) = v₀ + gt at every sample time and at
        t = steps·dt; returns (mean trajectory, final positions, final velocities, wall seconds)."""
        g = np.asarray(request.params["g"], dtype=float)
        x0, v0 = np.asarray(x0, dtype=float).reshape(-1, 3), np.asarray(v0, dtype=float).reshape(-1, 3)
        g_x = g * mutation.coef("kinematic.half")  # the ½ of ½gt² (mistake operators: pbm.mutation)
        late = mutation.shift("kinematic.time")  # t = k·dt after k steps
        timer = StepTimer()
        with timer:
            ts = request.sample_times()
            tk = ts if not late else (np.asarray(request.sample_steps(), dtype=float) + late) * request.dt
            xs = [kinematics.position(t, x0, v0, g_x).mean(axis=0) for t in tk]
            vs = [kinematics.velocity(t, v0, g).mean(axis=0) for t in tk]
            T = (request.steps + late) * request.dt
            x, v = kinematics.position(T, x0, v0, g_x), kinematics.velocity(T, v0, g)
        return {"t": ts.tolist(), "position": xs, "velocity": vs}, x, v, timer.wall_s

    @staticmethod
    def _mean(x: np.ndarray) -> list[float]:
        """The particles' mean (their sum where a mistake operator asks for it)."""
        how = mutation.variant("system.mean")
        if how is None:
            return x.mean(axis=0).tolist()
        return (x.sum(axis=0) / (1 if how == "sum" else max(len(x) - 1, 1))).tolist()

    @computes("kinematic", "semi_implicit")
    def run_particle(self, request: Request) -> Result:
        p = request.params
        if self.variant == "kinematic":
            traj, x, v, wall = self._kinematic(request, p["x0"], p["v0"])
            return self.result(request, {"final_position": x[0].tolist(), "final_velocity": v[0].tolist()},
                               trajectory=traj, wall_s=wall, steps=request.steps)
        system = ParticleSystem([p["x0"]], [p["v0"]], p["g"])
        traj, wall = self._run_system(request, system)
        values = {"final_position": system.x[0].tolist(), "final_velocity": system.v[0].tolist()}
        return self.result(request, values, trajectory=traj, wall_s=wall, steps=request.steps)

    @computes("kinematic", "semi_implicit")
    def run_particle_system(self, request: Request) -> Result:
        p = request.params
        v0 = np.asarray(p["initial_velocities"], dtype=float)
        if mutation.variant("system.velocities") == "first":  # (mistake operators: pbm.mutation)
            v0 = np.tile(v0[0], (len(v0), 1))
        if self.variant != "semi_implicit":  # the slides' explosion is kinematic (§1.2)
            _traj, x, v, wall = self._kinematic(request, np.tile(p["x0"], (len(v0), 1)), v0)
            values = {"final_position": self._mean(x), "final_velocity": self._mean(v), "final_positions": x.tolist()}
            return self.result(request, values, wall_s=wall, steps=request.steps)
        system = ParticleSystem(np.tile(p["x0"], (len(v0), 1)), v0, p["g"])
        timer = StepTimer()
        with timer:
            system.step_many(request.dt, request.steps)
        values = {"final_position": self._mean(system.x), "final_velocity": self._mean(system.v),
                  "final_positions": system.x.tolist()}
        return self.result(request, values, wall_s=timer.wall_s, steps=request.steps)

    @computes("semi_implicit")
    def run_bouncing_ball(self, request: Request) -> Result:
        """The slides' bounce; apex = highest y between two impacts, found at every step.  A flip of vy
        is an impact unless the ball was lying on the ground when the step began (y ≤ 0, vy = 0): with
        e = 0 it stops at its first impact, and the flips that keep it there are resting contact."""
        p = request.params
        system = ParticleSystem([p["x0"]], [p["v0"]], p["g"], restitution=p["restitution"])
        dt, recorded = request.dt, recorded_at(request)
        apexes, impacts = [], []
        top, prev_vy = system.x[0, 1], system.v[0, 1]
        ts, xs, vs = [0.0], [system.x[0].copy()], [system.v[0].copy()]
        late = mutation.shift("bounce.impact_time")  # the impact of step k is at k·dt
        apex_rule = mutation.variant("bounce.apex")  # the apex: the highest y since the impact
        at_turn, kept = apex_rule == "turn", apex_rule == "not_reset"
        rest_counted = mutation.variant("bounce.rest") == "counted"  # (a flip while lying counted as an impact)
        if 0 in recorded:  # (a sample recorded before its step: the first one is the initial state)
            ts.append(dt), xs.append(system.x[0].copy()), vs.append(system.v[0].copy())
        timer = StepTimer()
        with timer:
            for k in range(1, request.steps + 1):
                before = system.bounces[0]
                lying = system.x[0, 1] <= 0 and system.v[0, 1] == 0 and not rest_counted
                system.step(dt)
                y, vy = system.x[0, 1], system.v[0, 1]
                if system.bounces[0] != before and not lying:  # an impact in this step
                    impacts.append((k + late) * dt)
                if prev_vy > 0 >= vy and impacts:  # rising → falling after an impact: an apex
                    apexes.append(y if at_turn else top)
                top = y if system.bounces[0] != before and not kept else max(top, y)
                prev_vy = vy
                if k in recorded:
                    ts.append(recorded[k] * dt)
                    xs.append(system.x[0].copy())
                    vs.append(system.v[0].copy())
        values = {"apex_heights": apexes[: p["n_apex"]], "impact_times": impacts[: p["n_apex"]],
                  "final_position": system.x[0].tolist(), "final_velocity": system.v[0].tolist()}
        return self.result(request, values, trajectory={"t": ts, "position": xs, "velocity": vs},
                           wall_s=timer.wall_s, steps=request.steps)

    # -- rigid bodies ------------------------------------------------------------------------
    @computes("semi_implicit")
    def run_rigid_body_2d(self, request: Request) -> Result:
        p = request.params
        craft = Hovercraft(mass=p["mass"], inertia=p["inertia"], x=p["x0"], v=p["v0"],
                           angle=p["angle0"], omega=p["omega0"], drag=p["kd"],
                           thrusters=thrusters_from(p["thrusters"]), applied_torque=p["applied_torque"])
        dt = request.dt
        traj = {"t": [0.0], "position": [vec3(craft.x)], "velocity": [vec3(craft.v)],
                "angle": [float(craft.angle)], "angular_velocity": [float(craft.omega)]}
        timer = StepTimer()
        with timer:
            rows = fly(craft, schedule_at_step(p["schedule"], dt), dt, request.steps, recorded_at(request))
        for k, x, y, vx, vy, angle, omega in rows:
            traj["t"].append(k * dt)
            traj["position"].append([x, y, 0.0])
            traj["velocity"].append([vx, vy, 0.0])
            traj["angle"].append(angle)
            traj["angular_velocity"].append(omega)
        values = {"final_position": vec3(craft.x), "final_velocity": vec3(craft.v),
                  "final_angle": craft.angle, "final_angular_velocity": craft.omega}
        return self.result(request, values, trajectory=traj, wall_s=timer.wall_s, steps=request.steps)

    @computes("semi_implicit")
    def run_rigid_body_3d(self, request: Request) -> Result:
        p = request.params
        body = RigidBody3D(p["inertia_diagonal"], p["omega0"])
        dt, recorded = request.dt, recorded_at(request)
        traj = {"t": [0.0], "omega_body": [body.w.copy()]}
        # turned into quaternions at the end, all at once (a mistake operator's body reports its own quaternion)
        orientation = (lambda: body.R) if body.q_reported is None else (lambda: np.array(body.q_reported))
        rotations = [orientation()]
        if 0 in recorded:  # (a sample recorded before its step: the first one is the initial state)
            traj["t"].append(dt), traj["omega_body"].append(body.w.copy()), rotations.append(orientation())
        timer = StepTimer()
        with timer:
            for k in range(1, request.steps + 1):
                body.step(dt)
                if k in recorded:
                    traj["t"].append(recorded[k] * dt)
                    traj["omega_body"].append(body.w.copy())
                    rotations.append(orientation())
        if body.q_reported is None:
            traj["quaternion"] = list(quaternions_from_matrices(np.array(rotations)))
            final = quaternion_from_matrix(body.R).tolist()
        else:
            traj["quaternion"], final = list(np.array(rotations)), list(body.q_reported)
        values = {"final_angular_velocity": body.w.tolist(), "final_quaternion": final}
        return self.result(request, values, trajectory=traj, wall_s=timer.wall_s, steps=request.steps)

    # -- static models ----------------------------------------------------------------------
    def run_inertia(self, request: Request) -> Result:
        p = request.params
        dims = {k: p[k] for k in ("radius", "length", "size") if k in p}
        values = {"inertia_diagonal": inertia.formula(p["shape"], p["mass"], dims).tolist()}
        return self.result(request, values)

    def run_center_of_mass(self, request: Request) -> Result:
        p = request.params
        values = {"center_of_mass": mass.center_of_mass(p["positions"], p["masses"]).tolist(),
                  "total_mass": mass.total_mass(p["masses"], dims=len(p["positions"][0]))}
        return self.result(request, values)

    def run_newton(self, request: Request) -> Result:
        p = request.params
        values = {
            "net_force": newton.net_force(p["forces"]).tolist(),
            "acceleration": newton.acceleration(p["forces"], p["mass"]).tolist(),
            "linear_momentum": newton.linear_momentum(p["mass"], p["velocity"]).tolist(),
            "torque": newton.torque(p["application_points"], p["forces"]).tolist(),
            "angular_momentum": newton.angular_momentum(p["particle_positions"], p["particle_masses"],
                                                        p["particle_velocities"]).tolist(),
        }
        return self.result(request, values)

    def run_time_dilation(self, request: Request) -> Result:
        p = request.params
        c = dilation.speed_of_light()
        values = {"dilated_interval": dilation.dilated_interval(p["interval"], p["v"], c),
                  "dilation_excess": dilation.dilation_excess(p["interval"], p["v"], c)}
        return self.result(request, values)

    def run_light_clock(self, request: Request) -> Result:
        p = request.params
        trace = light_clock.simulate(p["mirror_distance"], p["v"], ticks=p["ticks"], c_m_s=dilation.speed_of_light())
        values = {"dilated_interval": trace.tick_period_earth_s, "proper_interval": trace.tick_period_ship_s,
                  "photon_speed_error": trace.max_photon_speed_error, "mirror_miss": trace.max_mirror_miss_m}
        return self.result(request, values)

    def run_stopwatch(self, request: Request) -> Result:
        return self.result(request, stopwatch.replay(request.params["events"]))


__all__ = ["ReferenceEngine"]
