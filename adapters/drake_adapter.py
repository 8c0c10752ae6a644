"""Drake (``pydrake``, ``MultibodyPlant``) as a harness engine: each lecture model as the smallest plant,
with Drake's continuous-time integrators and its discrete plant as variants.

Variants (``drake`` = ``drake:discrete``, Drake's own default: ``MultibodyPlantConfig.time_step`` is
1e-3 s > 0, a discrete plant):

- ``discrete``: ``MultibodyPlant(time_step=dt)`` with its default discrete contact solver (SAP with the
  ``lagged`` approximation in Drake 1.51).  Free motion is v ← v + dt·a, q ← q + dt·N(q)·v_new: the slides'
  semi-implicit Euler.  Joint damping is implicit in SAP, v ← (m v + dt F)/(m + dt k): a backward-Euler
  drag (measured in ``tests/test_engine_drake.py``).
- ``semi_explicit_euler``: the continuous plant (time_step = 0) with Drake's ``SemiExplicitEulerIntegrator``
  in fixed steps of dt: v ← v + dt·a(q, v), then q ← q + dt·N(q)·v_new, the slides' scheme (free fall
  ½|g|·t·dt below the parabola).
- ``rk3``: ``RungeKutta3Integrator`` with error control: a third-order solution propagated, the difference to
  an embedded second-order one as the error estimate (estimate order 3).
- ``implicit_euler``: ``ImplicitEulerIntegrator`` with error control: step doubling (one full step against
  two half steps, estimate order 2), the two half steps propagated; Newton with a finite-difference Jacobian.
- ``radau3``: the two-stage Radau IIA method (third order) with error control against an embedded
  implicit-trapezoid solution (estimate order 3).

Error control.  The harness sets ``self.accuracy`` (the target accuracy, default :data:`DEFAULT_ACCURACY`)
before a run of an error-controlled variant (:data:`DrakeEngine.ERROR_CONTROLLED`).  Drake keeps the local
error of each step ≤ accuracy in a weighted infinity norm: positions absolute, velocities absolute below
1 and relative above (characteristic time 1 s).  The request's dt is then only the maximum step and the
spacing of the samples: the adapter calls ``Simulator.AdvanceTo`` at each sample time (and, for the
bouncing ball, at every k·dt, to see every apex), and ``Result.steps`` is the integrator's own
``get_num_steps_taken()`` (the discrete plant: ``get_num_discrete_updates()``).  A per-step controller
keeps the estimate ≈ accuracy, so h ∝ a^(1/q) for estimate order q, steps ∝ a^(−1/q) and the global error
of a propagated order-p method ∝ h^p ∝ a^(p/q): ∝ a for RK3 and Radau3, ∝ √a for implicit Euler.

Frames: Drake takes any gravity vector and any half-space pose, so the scenarios' y-up world is used as it
is (no axis mapping): gravity is the scenario's g, the ground of the bouncing ball the half-space y ≤ 0.

Scenes (only what each needs; SceneGraph only for the bouncing ball):

- particle, particle_system: free bodies (``QuaternionFloatingJoint``) with the scenario's mass (1 kg each
  for the explosion) and a rotational inertia that only has to be valid (nothing turns them), no geometry.
- bouncing_ball: a sphere of the scenario's radius over a half-space, point contact (``ContactModel.kPoint``),
  frictionless, with explicit ``point_contact_stiffness`` and ``hunt_crossley_dissipation`` (below).
- rigid_body_2d: one body on a ``PlanarJoint`` (q = (x, y, Ω), v = (vx, vy, ω) in the world, the slides'
  state exactly, angle unbounded) with joint damping k_d on all three; each thruster a Drake ``Propeller``
  at r with its thrust axis along f in the body frame, so Drake computes R(Ω)f and r × f from the current
  pose at every stage; τ₀ as the plant's applied generalized force on Ω.
- rigid_body_3d: one free body with the scenario's principal moments, no gravity.  A free body's
  generalized velocity is ω in the *world* frame; the adapter reports ω_B = R_WBᵀ ω_W.
- inertia: Drake's ``SpatialInertia`` factories (``SolidSphereWithMass``, ``HollowSphereWithMass``,
  ``SolidBoxWithMass``, ``SolidCylinderWithMass``, ``SolidCapsuleWithMass``, ``ThinRodWithMass``); the
  laminae from Drake's ``UnitInertia`` factories with a zero extent along z, scaled by the mass in Drake's
  ``SpatialInertia(m, p_com, G)`` constructor: the disc ``UnitInertia.SolidCylinder(r, 0, z)``
  (I_xx = I_yy = m·r²/4, I_zz = m·r²/2, kg·m²), the rectangle a×b ``UnitInertia.SolidBox(a, b, 0)``
  (I_xx = m·b²/12, I_yy = m·a²/12, I_zz = m·(a² + b²)/12, kg·m²).  The ``…WithMass`` factories reject a
  length or depth of 0 (RuntimeError, "not positive and finite"), and ``pydrake.geometry``'s ``Cylinder``
  and ``Box`` raise SystemExit on it (which ends the process unless caught); the ``UnitInertia`` ones
  accept it (they raise only for a negative one; ``SolidBox``'s documentation calls a zero edge "a thin
  rectangular sheet"), so the lamina's moments are Drake's exactly, with no thickness to choose.  The ring
  is refused: Drake has no thin-ring factory.

Contact for the bouncing ball.  Drake's compliant point contact has no coefficient of restitution: the
normal force is Hunt–Crossley, f = k·x·(1 + d·ẋ) (x penetration, ẋ its rate, clamped at f ≥ 0), and its
restitution depends on d·v, the dissipation times the impact speed.  The adapter chooses
k = m·C/dt (ω = √(C/dt), C = 10 s⁻¹: MuJoCo's adapter uses the same natural frequency) and solves for the d
whose *first* bounce (impact speed v₁ = √(v₀² + 2gh₀), gravity included) has restitution e exactly
(:func:`hunt_crossley_dissipation_for`).  Later bounces hit slower and rebound with a higher restitution;
the record's notes give the restitution that the model predicts for each of them.  Both geometries get 2k and
d, so Drake's series combination is k and d.  Drake's ``penetration_allowance`` (1 mm by default) only
sets the stiffness of geometries without explicit properties, and the ``stiction_tolerance`` (1e-4 m/s)
only matters with friction: neither acts here, and the notes say so.

Timing: only the ``AdvanceTo`` calls and the state read-out at the samples are timed, after a
20-step warm-up on a throwaway copy of the scene.
"""

from __future__ import annotations

import functools
import importlib.util
import logging
import math
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from importlib import metadata
from typing import Any, ClassVar

import numpy as np

from pbm.protocol import Implementation, Request, Result, Setting, StepTimer, Unsupported

from .common import (
    WARM_UP_STEPS,
    BounceTracker,
    not_an_engine_model,
    scenario_shape,
    thrusters,
    thrusters_on_at,
)

#: pydrake importable here?  (Checked without importing it: ``pbm list`` stays fast.)
INSTALLED = importlib.util.find_spec("pydrake") is not None
NOT_INSTALLED = ("Drake is not installed here: pip install 'drake>=1.51' (pydrake is not importable, so no"
                 " Drake cell can run)")

#: variant → Drake's integration scheme name (``ResetIntegratorFromFlags``); None: the discrete plant
SCHEMES: dict[str, str | None] = {
    "discrete": None,
    "semi_explicit_euler": "semi_explicit_euler",
    "rk3": "runge_kutta3",
    "implicit_euler": "implicit_euler",
    "radau3": "radau3",
}

#: target accuracy of the error-controlled variants when the harness sets none
DEFAULT_ACCURACY = 1e-6

#: Drake's defaults for what the adapter changes
DEFAULT_TIME_STEP_S = 1e-3  # MultibodyPlantConfig.time_step
DEFAULT_SCHEME = "runge_kutta3"  # SimulatorConfig.integration_scheme
DEFAULT_MAX_STEP_S = 0.1  # SimulatorConfig.max_step_size
DEFAULT_SIM_ACCURACY = 1e-4  # SimulatorConfig.accuracy
DEFAULT_GRAVITY = [0.0, 0.0, -9.81]
DEFAULT_CONTACT_MODEL = "hydroelastic_with_fallback"  # MultibodyPlantConfig.contact_model
DEFAULT_PENETRATION_ALLOWANCE_M = 1e-3
DEFAULT_STICTION_TOLERANCE_M_S = 1e-4

#: C in ω = √(C/dt), s⁻¹: the contact's natural frequency (as in the MuJoCo adapter)
CONTACT_STIFFNESS_C = 10.0

#: the rotational inertia of a particle's body, per kg (only has to be valid: nothing turns it)
PARTICLE_GYRATION_M2 = 1e-2

#: the most free bodies each kind of variant runs (particle_system), and why (measured, docs/engines/drake.md)
MAX_BODIES = {"discrete": 300, "implicit_euler": 100, "radau3": 100}
MAX_BODIES_WHY = {
    "discrete": "Drake's discrete plant's update grows about as n² with free bodies (0.05 ms a step at 10, 0.5 ms"
                " at 100, 5 ms at 300, 150–260 ms at 1000): one run at dt = 1e-3 would take minutes",
    "implicit_euler": "Drake's implicit integrators form and factor a dense finite-difference Jacobian of the"
                      " whole state, (13n)² entries (1.35 GB at n = 1000), 17 ms a step already at n = 100",
    "radau3": "Drake's implicit integrators form and factor a dense finite-difference Jacobian of the whole"
              " state, (13n)² entries (1.35 GB at n = 1000), about 50 ms a step already at n = 100",
}

#: inertia shapes Drake has no factory for, and why
NO_SUCH_SHAPE: dict[str, str] = {
    "ring": "Drake has no thin-ring factory: SpatialInertia and UnitInertia offer solids, a hollow sphere,"
            " a thin rod and thin sheets (a zero extent), but no ring, and UnitInertia.AxiallySymmetric would"
            " take the moments from our own formula, not Drake's",
}


@functools.cache
def drake_version() -> str:
    try:
        return f"drake {metadata.version('drake')}"
    except metadata.PackageNotFoundError:  # a source build: no wheel metadata
        return "drake (version unknown)"


@contextmanager
def drake_warnings() -> Iterator[list[str]]:
    """Collect what Drake logs at WARNING and above inside the block (pydrake routes its C++ log to the
    Python logger ``drake``) instead of letting it reach stderr."""
    caught: list[str] = []

    class Collect(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            caught.append(" ".join(record.getMessage().split()))

    logger = logging.getLogger("drake")
    handler, propagate = Collect(level=logging.WARNING), logger.propagate
    logger.addHandler(handler)
    logger.propagate = False
    try:
        yield caught
    finally:
        logger.removeHandler(handler)
        logger.propagate = propagate


# -- Hunt–Crossley restitution --------------------------------------------------------------------

@functools.lru_cache(maxsize=4096)
def hunt_crossley_restitution(dissipation: float, speed: float, omega: float, g: float) -> float:
    """Restitution of Drake's point contact f = m ω² x (1 + d ẋ), f ≥ 0, with gravity g pressing the ball in,
    for an impact at ``speed`` (m/s): the exit speed at x = 0 over the entry speed (solved with scipy's
    DOP853 at rtol 1e-12; the force stays ≥ 0 while 1 + d ẋ ≥ 0, and the ball leaves where x returns to 0
    or, if earlier, where the force vanishes and it flies off — from below the ground, and then climbs
    back to x = 0 under gravity alone).  Kept per process: a pure function of its arguments, and the ladder
    asks for the same ones at every repeat of a point (a solve costs ≈ 20 ms, a brentq for d ≈ 15 solves)."""
    from scipy.integrate import solve_ivp

    def rhs(_t, y):
        x, xd = y
        f = omega * omega * x * (1.0 + dissipation * xd)
        return [xd, g - max(f, 0.0)]

    def back(_t, y):  # x returns to 0 going out
        return y[0]

    back.terminal, back.direction = True, -1.0
    t_end = 50.0 / omega
    sol = solve_ivp(rhs, (0.0, t_end), [0.0, speed], method="DOP853", rtol=1e-12, atol=1e-15, events=back,
                    max_step=0.05 / omega)
    if not sol.t_events[0].size:
        return 0.0  # it never comes back out (overdamped to rest in the ground)
    return float(-sol.y_events[0][0][1] / speed)


@functools.lru_cache(maxsize=1024)
def hunt_crossley_dissipation_for(e: float, speed: float, omega: float, g: float) -> float:
    """The Hunt–Crossley dissipation d (s/m) whose bounce at ``speed`` has restitution e (0 < e ≤ 1)."""
    from scipy.optimize import brentq

    if not 0.0 < e <= 1.0:
        raise Unsupported(f"Drake's compliant point contact gives restitutions in (0, 1], not e = {e:g}")
    if e == 1.0 and g == 0.0:
        return 0.0
    def f(d: float) -> float:
        return hunt_crossley_restitution(d, speed, omega, g) - e

    if f(0.0) <= 0.0:  # gravity during the contact alone already costs this much
        raise Unsupported(f"restitution e = {e:g} is above what an undamped contact gives here"
                          f" ({hunt_crossley_restitution(0.0, speed, omega, g):.6g})")
    hi = 1.0 / speed
    while f(hi) > 0.0:
        hi *= 2.0
        if hi > 1e6:
            raise Unsupported(f"restitution e = {e:g} needs a dissipation above 1e6 s/m")
    return float(brentq(f, 0.0, hi, xtol=1e-14, rtol=1e-13))


# -- the engine ------------------------------------------------------------------------------------

@dataclass
class Scene:
    """A built Drake system with its simulator, ready to advance."""

    simulator: Any
    plant: Any
    plant_context: Any
    root_context: Any
    extra: dict[str, Any]


class DrakeEngine(Implementation):
    name = "drake"
    VARIANTS: ClassVar[list[str]] = list(SCHEMES)
    DEFAULT_VARIANT = "discrete"
    #: variants whose integrator chooses its own steps to meet ``accuracy``
    ERROR_CONTROLLED: ClassVar[frozenset[str]] = frozenset({"rk3", "implicit_euler", "radau3"})
    #: their target accuracy when the harness sets none
    DEFAULT_ACCURACY = DEFAULT_ACCURACY

    #: the target accuracy of the error-controlled variants (set by the harness before a run)
    accuracy: float | None = None

    def __init__(self, variant: str | None = None) -> None:
        super().__init__(variant)
        if (variant or self.DEFAULT_VARIANT) not in SCHEMES:
            raise Unsupported(f"unknown Drake variant {variant!r}")

    # -- identity ----------------------------------------------------------------------------------
    @property
    def kind(self) -> str:
        return self.variant or self.DEFAULT_VARIANT

    @property
    def discrete(self) -> bool:
        return SCHEMES[self.kind] is None

    @property
    def error_controlled(self) -> bool:
        return self.kind in self.ERROR_CONTROLLED

    @property
    def target_accuracy(self) -> float:
        return float(self.accuracy) if self.accuracy is not None else float(self.DEFAULT_ACCURACY)

    def version(self) -> str:
        return drake_version()

    def run(self, request: Request) -> Result:
        """Run the model; Drake's logged warnings become notes of the result."""
        with drake_warnings() as caught:
            result = super().run(request)
        for msg, n in Counter(caught).items():
            result.notes.append(f"Drake warned: {msg}" + (f" ({n} times)" if n > 1 else ""))
        return result

    def supports(self, model: str, scenario: str | None = None) -> str | None:
        if not INSTALLED:
            return NOT_INSTALLED
        why = not_an_engine_model(model)
        if why is not None:
            return why
        if model == "inertia":
            shape = scenario_shape(scenario)
            if shape in NO_SUCH_SHAPE:
                return NO_SUCH_SHAPE[shape]
        return super().supports(model, scenario)

    # -- building and stepping ---------------------------------------------------------------------
    def _plant(self, dt: float):
        from pydrake.multibody.plant import MultibodyPlant

        return MultibodyPlant(time_step=dt if self.discrete else 0.0)

    def _simulate(self, system: Any, plant: Any, dt: float, extra: dict[str, Any] | None = None,
                  setup: Any = None) -> Scene:
        """A Simulator over ``system`` with the variant's integrator; ``setup(plant, plant_context,
        root_context)`` writes the initial state (and fixed inputs) before it is initialized."""
        from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator

        sim = Simulator(system)
        root = sim.get_mutable_context()
        pctx = plant.GetMyMutableContextFromRoot(root) if system is not plant else root
        if setup is not None:
            setup(plant, pctx, root)
        if not self.discrete:
            integ = ResetIntegratorFromFlags(sim, SCHEMES[self.kind], dt)
            if self.error_controlled:
                integ.set_target_accuracy(self.target_accuracy)
            else:
                integ.set_fixed_step_mode(True)
        sim.Initialize()
        return Scene(sim, plant, pctx, root, extra or {})

    def steps_taken(self, scene: Scene) -> int:
        if self.discrete:  # Drake 1.51's discrete plant advances by unrestricted updates (sampled ports)
            sim = scene.simulator
            return int(sim.get_num_unrestricted_updates() + sim.get_num_discrete_updates())
        return int(scene.simulator.get_integrator().get_num_steps_taken())

    def step_times(self, request: Request) -> np.ndarray:
        """The time after each step k = 0 … steps, as the boundaries of AdvanceTo.

        The fixed-step integrator advances its clock by t ← t + dt, so k·dt can fall an ulp beyond it, and
        AdvanceTo(k·dt) then takes an extra step of ~1e-16 s (50 extra steps in 10 000 at 100 samples).
        The boundaries are therefore the same running sum, and the integrator takes exactly dt every step.
        The discrete plant and the error-controlled integrators stop at k·dt itself."""
        if self.discrete or self.error_controlled:
            return np.arange(request.steps + 1) * request.dt
        return np.concatenate([[0.0], np.cumsum(np.full(request.steps, request.dt))])

    def _warm_up(self, build, request: Request) -> None:
        """Build a throwaway copy of the scene and advance it WARM_UP_STEPS steps, untimed."""
        scene = build()
        for t in self.step_times(request)[1 : min(WARM_UP_STEPS, request.steps) + 1]:
            scene.simulator.AdvanceTo(float(t))

    def _sampled(self, request: Request, scene: Scene, read) -> tuple[list[Any], float]:
        """AdvanceTo each sample time, reading ``read(scene)`` there; (readings, wall s)."""
        out = [read(scene)]
        times = self.step_times(request)[request.sample_steps()[1:]]
        advance = scene.simulator.AdvanceTo
        timer = StepTimer()
        with timer:
            for t in times:
                advance(float(t))
                out.append(read(scene))
        return out, timer.wall_s

    # -- records -----------------------------------------------------------------------------------
    def _common_config(self, dt: float, gravity: list[float] | None, gravity_why: str) -> dict[str, Setting]:
        cfg: dict[str, Setting] = {}
        if self.discrete:
            cfg["plant.time_step"] = Setting(dt, DEFAULT_TIME_STEP_S, "the request's dt: a discrete plant"
                                             " stepping v ← v + dt·a, q ← q + dt·N(q)·v_new with its contact"
                                             " solver (SAP, lagged approximation: Drake's default)")
        else:
            cfg["plant.time_step"] = Setting(0.0, DEFAULT_TIME_STEP_S,
                                             "a continuous-time plant, integrated by the variant's integrator")
            cfg["simulator.integration_scheme"] = Setting(SCHEMES[self.kind], DEFAULT_SCHEME, "the variant")
            cfg["integrator.max_step_size"] = Setting(dt, DEFAULT_MAX_STEP_S,
                                                      "the request's dt" + ("" if self.error_controlled
                                                                            else ", every step"))
            if self.error_controlled:
                cfg["integrator.target_accuracy"] = Setting(
                    self.target_accuracy, DEFAULT_SIM_ACCURACY,
                    "the harness's target accuracy (local error per step, weighted infinity norm)"
                    if self.accuracy is not None else
                    f"unset by the harness: the adapter's default {DEFAULT_ACCURACY:g}")
            else:
                cfg["integrator.fixed_step_mode"] = Setting(True, False, "fixed steps of dt (no error"
                                                            " estimate: semi-explicit Euler has none)")
        if gravity is not None:
            cfg["gravity"] = Setting(gravity, DEFAULT_GRAVITY, gravity_why)
        return cfg

    def _notes(self, scene: Scene, request: Request) -> list[str]:
        notes = []
        if self.error_controlled:
            integ = scene.simulator.get_integrator()
            n = integ.get_num_steps_taken()
            notes.append(
                f"{self.kind} at target accuracy {self.target_accuracy:g}: {n} steps (the request's"
                f" {request.steps} × dt would be {request.steps}), largest {integ.get_largest_step_size_taken():.3g} s,"
                f" smallest {integ.get_smallest_adapted_step_size_taken():.3g} s,"
                f" {integ.get_num_step_shrinkages_from_error_control()} shrinkages from error control,"
                f" {integ.get_num_derivative_evaluations()} derivative evaluations; the state is reported at"
                " the sample times (AdvanceTo), dt is the maximum step")
        elif self.discrete:
            notes.append("discrete plant: one SAP update per dt; free motion is semi-implicit Euler")
        else:
            notes.append("semi-explicit Euler in fixed steps: v first, then q with the new v (the slides'"
                         " scheme, ½|g|·t·dt below the parabola in free fall)")
        return notes

    # -- particles ---------------------------------------------------------------------------------
    def _free_bodies(self, plant: Any, masses: list[float]) -> list[Any]:
        from pydrake.multibody.tree import SpatialInertia, UnitInertia

        unit = UnitInertia.TriaxiallySymmetric(PARTICLE_GYRATION_M2)
        return [plant.AddRigidBody(f"particle{i}", SpatialInertia(float(m), np.zeros(3), unit))
                for i, m in enumerate(masses)]

    def _gravity_config(self, g: Any) -> tuple[list[float], str]:
        return [float(c) + 0.0 for c in g], ("the scenario's g in its own y-up axes: Drake takes any gravity"
                                            " vector, so nothing is mapped")

    def run_particle(self, request: Request) -> Result:
        """One free body with the scenario's mass, no geometry; gravity the scenario's vector."""
        p = request.params
        gravity, gwhy = self._gravity_config(p["g"])
        x0, v0 = np.asarray(p["x0"], float), np.asarray(p["v0"], float)

        def build() -> Scene:
            from pydrake.math import RigidTransform
            from pydrake.multibody.math import SpatialVelocity

            plant = self._plant(request.dt)
            (body,) = self._free_bodies(plant, [float(p.get("mass", 1.0))])
            plant.mutable_gravity_field().set_gravity_vector(gravity)
            plant.Finalize()

            def setup(pl, ctx, _root):
                pl.SetFreeBodyPose(ctx, body, RigidTransform(x0))
                pl.SetFreeBodySpatialVelocity(ctx, body, SpatialVelocity(np.zeros(3), v0))

            return self._simulate(plant, plant, request.dt, setup=setup)

        self._warm_up(build, request)
        scene = build()
        # QuaternionFloatingJoint: q = (qw, qx, qy, qz, x, y, z), v = (ω_W, v_W)
        reads, wall = self._sampled(request, scene,
                                    lambda s: s.plant.GetPositionsAndVelocities(s.plant_context).copy())
        xv = np.asarray(reads)
        pos, vel = (xv[:, 4:7] + 0.0).tolist(), (xv[:, 10:13] + 0.0).tolist()
        traj = {"t": request.sample_times().tolist(), "position": pos, "velocity": vel}
        values = {"final_position": pos[-1], "final_velocity": vel[-1]}
        cfg = self._common_config(request.dt, gravity, gwhy)
        return self.result(request, values, trajectory=traj, config=cfg, notes=self._notes(scene, request),
                           wall_s=wall, steps=self.steps_taken(scene))

    def run_particle_system(self, request: Request) -> Result:
        """n free bodies of 1 kg, all at x₀, no geometry; one AdvanceTo(T) (only the final state is output)."""
        p = request.params
        v0 = np.asarray(p["initial_velocities"], dtype=float)
        n = len(v0)
        limit = MAX_BODIES.get(self.kind)
        if limit is not None and n > limit:
            raise Unsupported(f"{n} particles: the adapter runs drake:{self.kind} up to n = {limit};"
                              f" {MAX_BODIES_WHY[self.kind]}")
        gravity, gwhy = self._gravity_config(p["g"])
        x0 = np.asarray(p["x0"], float)

        def build() -> Scene:
            plant = self._plant(request.dt)
            self._free_bodies(plant, [1.0] * n)
            plant.mutable_gravity_field().set_gravity_vector(gravity)
            plant.Finalize()

            def setup(pl, ctx, _root):
                q = np.zeros((n, 7))
                q[:, 0] = 1.0
                q[:, 4:7] = x0
                v = np.zeros((n, 6))
                v[:, 3:6] = v0
                pl.SetPositions(ctx, q.ravel())
                pl.SetVelocities(ctx, v.ravel())

            return self._simulate(plant, plant, request.dt, setup=setup)

        self._warm_up(build, request)
        scene = build()
        timer = StepTimer()
        with timer:
            scene.simulator.AdvanceTo(float(self.step_times(request)[-1]))
            xv = scene.plant.GetPositionsAndVelocities(scene.plant_context).copy()
        q, v = xv[: 7 * n].reshape(n, 7), xv[7 * n:].reshape(n, 6)
        x, vel = q[:, 4:7] + 0.0, v[:, 3:6] + 0.0
        values = {"final_position": x.mean(axis=0).tolist(), "final_velocity": vel.mean(axis=0).tolist(),
                  "final_positions": x.tolist()}
        cfg = self._common_config(request.dt, gravity, gwhy)
        cfg["body.mass"] = Setting(1.0, None, "each particle 1 kg (the model's; the motion does not depend on it)")
        return self.result(request, values, config=cfg, notes=self._notes(scene, request), wall_s=timer.wall_s,
                           steps=self.steps_taken(scene))

    # -- bouncing ball -----------------------------------------------------------------------------
    def contact_parameters(self, request: Request) -> dict[str, float]:
        """k (N/m), ω (rad/s), d (s/m) and the first impact speed v₁ (m/s) of the ball's point contact."""
        p = request.params
        g = abs(float(p["g"][1]))
        mass = 1.0
        omega = math.sqrt(CONTACT_STIFFNESS_C / request.dt)
        h0, vy0 = float(p["x0"][1]), float(p["v0"][1])
        v1 = math.sqrt(vy0 * vy0 + 2.0 * g * h0)
        d = hunt_crossley_dissipation_for(float(p["restitution"]), v1, omega, g)
        return {"k": mass * omega * omega, "omega": omega, "d": d, "v1": v1, "g": g, "mass": mass}

    def run_bouncing_ball(self, request: Request) -> Result:
        """A frictionless sphere over the half-space y ≤ 0, point contact, Hunt–Crossley (module docstring)."""
        p = request.params
        if any(float(c) != 0.0 for i, c in enumerate(p["g"]) if i != 1):
            raise Unsupported("the ground is y = 0: gravity must point along y")
        dt, r = request.dt, float(p["radius"])
        cp = self.contact_parameters(request)
        gravity, gwhy = self._gravity_config(p["g"])
        x0 = np.asarray(p["x0"], float) + [0.0, r, 0.0]  # the scenario's heights are of the lowest point
        v0 = np.asarray(p["v0"], float)

        def build() -> Scene:
            from pydrake.geometry import AddContactMaterial, HalfSpace, ProximityProperties, Sphere
            from pydrake.math import RigidTransform
            from pydrake.multibody.math import SpatialVelocity
            from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, ContactModel, CoulombFriction
            from pydrake.multibody.tree import SpatialInertia
            from pydrake.systems.framework import DiagramBuilder

            builder = DiagramBuilder()
            plant, _sg = AddMultibodyPlantSceneGraph(builder, time_step=dt if self.discrete else 0.0)
            ball = plant.AddRigidBody("ball", SpatialInertia.SolidSphereWithMass(cp["mass"], r))
            props = ProximityProperties()
            AddContactMaterial(dissipation=cp["d"], point_stiffness=2.0 * cp["k"],
                               friction=CoulombFriction(0.0, 0.0), properties=props)
            plant.RegisterCollisionGeometry(ball, RigidTransform(), Sphere(r), "ball", props)
            plant.RegisterCollisionGeometry(plant.world_body(), HalfSpace.MakePose([0.0, 1.0, 0.0], [0.0, 0.0, 0.0]),
                                            HalfSpace(), "ground", props)
            plant.set_contact_model(ContactModel.kPoint)
            plant.mutable_gravity_field().set_gravity_vector(gravity)
            plant.Finalize()
            diagram = builder.Build()

            def setup(pl, ctx, _root):
                pl.SetFreeBodyPose(ctx, ball, RigidTransform(x0))
                pl.SetFreeBodySpatialVelocity(ctx, ball, SpatialVelocity(np.zeros(3), v0))

            return self._simulate(diagram, plant, dt, setup=setup)

        self._warm_up(build, request)
        scene = build()
        samples = set(request.sample_steps())
        tracker = BounceTracker(float(p["x0"][1]), float(p["v0"][1]))
        plant, ctx, advance = scene.plant, scene.plant_context, scene.simulator.AdvanceTo
        xv0 = plant.GetPositionsAndVelocities(ctx).copy()
        qs, vs = [xv0[4:7]], [xv0[10:13]]
        times = self.step_times(request).tolist()
        timer = StepTimer()
        with timer:
            for k in range(1, request.steps + 1):
                advance(times[k])
                xv = plant.GetPositionsAndVelocities(ctx)
                tracker.update(k * dt, xv[5] - r, xv[11])
                if k in samples:
                    qs.append(xv[4:7].copy())
                    vs.append(xv[10:13].copy())
        pos = (np.asarray(qs) - [0.0, r, 0.0] + 0.0).tolist()
        vel = (np.asarray(vs) + 0.0).tolist()
        n_apex = int(p["n_apex"])
        values = {"apex_heights": tracker.apex_heights[:n_apex], "impact_times": tracker.impact_times[:n_apex],
                  "final_position": pos[-1], "final_velocity": vel[-1]}
        cfg = self._common_config(dt, gravity, gwhy)
        e = float(p["restitution"])
        cfg.update({
            "plant.contact_model": Setting("point", DEFAULT_CONTACT_MODEL,
                                           "a sphere on a half-space: point contact (hydroelastic needs"
                                           " compliant-hydroelastic properties, and its fallback is this)"),
            "proximity.point_contact_stiffness": Setting(
                2.0 * cp["k"], "from penetration_allowance (m·g/δ)",
                f"2k on both geometries, combined in series to k = m·ω² = {cp['k']:.6g} N/m with"
                f" ω = √({CONTACT_STIFFNESS_C:g}/dt) = {cp['omega']:.6g} rad/s (the MuJoCo adapter's contact"
                " frequency): resolved by the step, ω·dt = √(C·dt)"),
            "proximity.hunt_crossley_dissipation": Setting(
                cp["d"], "from penetration_allowance (critically damped)",
                f"Drake has no restitution coefficient: d = {cp['d']:.6g} s/m gives the first bounce"
                f" (impact at v₁ = {cp['v1']:.6g} m/s, gravity included) restitution e = {e:g} exactly"),
            "proximity.friction": Setting([0.0, 0.0], "required", "frictionless: the slides' bounce changes v_y"
                                                                  " only"),
            "body.mass": Setting(cp["mass"], None, "the ball's mass (the scenario has none; the motion does not"
                                                   " depend on it)"),
        })
        speeds, e_n = [cp["v1"]], []
        for _ in range(n_apex):
            e_n.append(hunt_crossley_restitution(cp["d"], speeds[-1], cp["omega"], cp["g"]))
            speeds.append(speeds[-1] * e_n[-1])
        notes = self._notes(scene, request) + [
            ("Drake's point contact is Hunt–Crossley, f = k·x·(1 + d·ẋ): its restitution depends on the impact"
             " speed; with d set for the first bounce, the model's restitution of bounces 1…"
             f"{n_apex} is {', '.join(f'{x:.4f}' for x in e_n)} (each slower impact loses less), so the apex"
             " heights drift above e^(2n)·h₀"),
            (f"penetration_allowance ({DEFAULT_PENETRATION_ALLOWANCE_M:g} m) is unused: it only sets the"
             " stiffness and dissipation of geometries without explicit properties (with those critically"
             " damped defaults the ball never leaves the ground); stiction_tolerance"
             f" ({DEFAULT_STICTION_TOLERANCE_M_S:g} m/s) only matters with friction, and the contact is"
             " frictionless"),
            (f"each contact lasts ≈ π/ω = {math.pi / cp['omega']:.4g} s (a soft contact): later impacts are that"
             " much later than the rigid-contact truth"),
            "heights are of the lowest point, centre y − radius",
        ]
        return self.result(request, values, trajectory={"t": request.sample_times().tolist(), "position": pos,
                                                        "velocity": vel},
                           config=cfg, notes=notes, wall_s=timer.wall_s, steps=self.steps_taken(scene))

    # -- rigid bodies ------------------------------------------------------------------------------
    def run_rigid_body_2d(self, request: Request) -> Result:
        """One body on a PlanarJoint with damping k_d; each thruster a Propeller at r along f (body frame)."""
        p = request.params
        dt, m, inertia, kd = request.dt, float(p["mass"]), float(p["inertia"]), float(p["kd"])
        table = thrusters(request)
        names = [name for name, _, _ in table]
        tau0 = float(p["applied_torque"])
        schedule = p["schedule"]
        T = float(request.duration)

        # The thrusters on at t are those with start ≤ t < end.  The fixed-step variants and the discrete plant
        # switch at the step k where the slides' loop does (the first k whose k·dt is in the new segment), with
        # the thrusters on at t = k·dt; the error-controlled ones at the segment's own times, as the ODE truth.
        raw = sorted({c for seg in schedule for c in (float(seg["start"]), float(seg["end"])) if 0.0 < c < T})
        if self.error_controlled:
            switches = [(c, c) for c in raw]
        else:
            ks = sorted({k for k in (math.ceil(c / dt - 1e-9) for c in raw) if 0 < k < request.steps})
            grid = self.step_times(request)
            switches = [(float(grid[k]), k * dt) for k in ks]

        def command(t: float) -> np.ndarray:
            on = thrusters_on_at(schedule, t)
            return np.array([1.0 if name in on else 0.0 for name in names])

        def build() -> Scene:
            from pydrake.math import RigidTransform, RotationMatrix
            from pydrake.multibody.plant import Propeller, PropellerInfo
            from pydrake.multibody.tree import PlanarJoint, RotationalInertia, SpatialInertia
            from pydrake.systems.framework import DiagramBuilder

            builder = DiagramBuilder()
            plant = builder.AddSystem(self._plant(dt))
            body = plant.AddRigidBody("craft", SpatialInertia.MakeFromCentralInertia(
                m, np.zeros(3), RotationalInertia(inertia, inertia, inertia)))
            joint = plant.AddJoint(PlanarJoint("planar", plant.world_frame(), body.body_frame(),
                                               damping=[kd, kd, kd]))
            plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
            plant.Finalize()
            infos = []
            for _, r, f in table:
                mag = math.hypot(f[0], f[1])
                if mag > 0:
                    z = np.array([f[0] / mag, f[1] / mag, 0.0])  # thrust axis: the propeller frame's +z
                    x = np.array([0.0, 0.0, 1.0])
                    R = RotationMatrix(np.column_stack([x, np.cross(z, x), z]))
                else:
                    R = RotationMatrix()
                infos.append(PropellerInfo(body.index(), RigidTransform(R, [r[0], r[1], 0.0]), mag, 0.0))
            extra: dict[str, Any] = {"joint": joint}
            if infos:
                props = builder.AddSystem(Propeller(infos))
                builder.Connect(plant.get_body_poses_output_port(), props.get_body_poses_input_port())
                builder.Connect(props.get_spatial_forces_output_port(), plant.get_applied_spatial_force_input_port())
                builder.ExportInput(props.get_command_input_port(), "command")
                extra["has_command"] = True
            diagram = builder.Build()

            def setup(pl, ctx, root):
                joint.set_translation(ctx, [float(p["x0"][0]), float(p["x0"][1])])
                joint.set_rotation(ctx, float(p["angle0"]))
                joint.set_translational_velocity(ctx, [float(p["v0"][0]), float(p["v0"][1])])
                joint.set_angular_velocity(ctx, float(p["omega0"]))
                if tau0:
                    pl.get_applied_generalized_force_input_port().FixValue(ctx, [0.0, 0.0, tau0])
                if infos:
                    diagram.get_input_port(0).FixValue(root, command(0.0))
                    extra["command"] = (diagram.get_input_port(0), root)

            return self._simulate(diagram, plant, dt, extra=extra, setup=setup)

        self._warm_up(build, request)
        scene = build()
        sample_t = request.sample_times()
        # (time, 0 = switch the thrusters to those on at t_on, 1 = a sample): a switch at a sample time follows it
        sample_at = self.step_times(request)[request.sample_steps()[1:]]
        events = sorted([(float(t), 1, 0.0) for t in sample_at] + [(t, 0, t_on) for t, t_on in switches],
                        key=lambda e: (e[0], -e[1]))
        plant, ctx, advance = scene.plant, scene.plant_context, scene.simulator.AdvanceTo
        port = scene.extra.get("command")
        rows = [plant.GetPositionsAndVelocities(ctx).copy()]
        timer = StepTimer()
        with timer:
            for t, is_sample, t_on in events:
                advance(t)
                if is_sample:
                    rows.append(plant.GetPositionsAndVelocities(ctx).copy())
                elif port is not None:
                    port[0].FixValue(port[1], command(t_on))
        xv = np.asarray(rows)
        k = len(xv)
        zeros = np.zeros(k)
        traj = {"t": sample_t.tolist(),
                "position": np.column_stack([xv[:, 0], xv[:, 1], zeros]).tolist(),
                "velocity": np.column_stack([xv[:, 3], xv[:, 4], zeros]).tolist(),
                "angle": xv[:, 2].tolist(), "angular_velocity": xv[:, 5].tolist()}
        values = {"final_position": traj["position"][-1], "final_velocity": traj["velocity"][-1],
                  "final_angle": traj["angle"][-1], "final_angular_velocity": traj["angular_velocity"][-1]}
        cfg = self._common_config(dt, [0.0, 0.0, 0.0], "the hovercraft moves in a horizontal plane")
        cfg.update({
            "joint": Setting("PlanarJoint (x, y, Ω) to the world", "a free body",
                             "the slides' planar state as generalized coordinates, angle unbounded"),
            "joint.damping": Setting([kd, kd, kd], [0.0, 0.0, 0.0],
                                     "the slides' drag −k_d·v and −k_d·ω as the planar joint's damping"),
            "propellers": Setting("one Propeller per thruster at r, thrust axis along f, thrust |f|, moment 0",
                                  "none", "engine force R(Ω)f at the engine's point, from the current pose"
                                          " at every evaluation"),
        })
        if tau0:
            cfg["applied_generalized_force"] = Setting([0.0, 0.0, tau0], [0.0, 0.0, 0.0],
                                                       "the scenario's constant torque on Ω")
        notes = self._notes(scene, request)
        if self.discrete:
            notes.append("the discrete plant (SAP) integrates joint damping implicitly:"
                         " v ← (m v + dt F)/(m + dt k), a backward-Euler drag, not the slides' explicit one")
        elif self.error_controlled:
            notes.append("thrusters switch at the schedule's own times (AdvanceTo each switch), as the ODE truth")
        return self.result(request, values, trajectory=traj, config=cfg, notes=notes, wall_s=timer.wall_s,
                           steps=self.steps_taken(scene))

    def run_rigid_body_3d(self, request: Request) -> Result:
        """One free body with the scenario's principal moments, no gravity; ω_B = R_WBᵀ ω_W."""
        p = request.params
        inertia = [float(c) for c in p["inertia_diagonal"]]
        w0 = np.asarray(p["omega0"], float)

        def build() -> Scene:
            from pydrake.math import RigidTransform
            from pydrake.multibody.math import SpatialVelocity
            from pydrake.multibody.tree import RotationalInertia, SpatialInertia

            plant = self._plant(request.dt)
            body = plant.AddRigidBody("box", SpatialInertia.MakeFromCentralInertia(
                float(p["mass"]), np.zeros(3), RotationalInertia(*inertia)))
            plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
            plant.Finalize()

            def setup(pl, ctx, _root):
                pl.SetFreeBodyPose(ctx, body, RigidTransform())
                pl.SetFreeBodySpatialVelocity(ctx, body, SpatialVelocity(w0, np.zeros(3)))  # R = I: ω_W = ω_B

            return self._simulate(plant, plant, request.dt, setup=setup)

        self._warm_up(build, request)
        scene = build()
        reads, wall = self._sampled(request, scene,
                                    lambda s: s.plant.GetPositionsAndVelocities(s.plant_context).copy())
        xv = np.asarray(reads)
        quat = xv[:, 0:4]
        norms = np.linalg.norm(quat, axis=1)
        quat = quat / norms[:, None]
        quat = quat * np.where(quat[:, :1] >= 0, 1.0, -1.0)  # w ≥ 0, as the reference reports
        omega_w = xv[:, 7:10]
        w, x, y, z = quat.T
        R = np.stack([
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ], axis=1)
        omega_b = np.einsum("kji,kj->ki", R, omega_w)  # R_WBᵀ ω_W
        traj = {"t": request.sample_times().tolist(), "omega_body": omega_b.tolist(), "quaternion": quat.tolist(),
                "quaternion_norm": norms.tolist()}
        values = {"final_angular_velocity": traj["omega_body"][-1], "final_quaternion": traj["quaternion"][-1]}
        cfg = self._common_config(request.dt, [0.0, 0.0, 0.0], "torque-free rotation: no gravity")
        notes = self._notes(scene, request) + [
            ("a free body's generalized velocity is ω in the world frame; reported is ω_B = R_WBᵀ·ω_W with R_WB"
             " from the normalized quaternion (w, x, y, z), body to world"),
            (f"the integrated quaternion's norm ranges over [{norms.min():.15g}, {norms.max():.15g}]: Drake does"
             " not renormalize it (trajectory quaternion_norm); reported is the normalized quaternion"),
        ]
        return self.result(request, values, trajectory=traj, config=cfg, notes=notes, wall_s=wall,
                           steps=self.steps_taken(scene))

    # -- inertia -----------------------------------------------------------------------------------
    def run_inertia(self, request: Request) -> Result:
        """The moments from Drake's SpatialInertia factory for the shape (symmetry axis z), kg·m².

        A lamina lies in the x–y plane with no extent along z.  Drake's ``…WithMass`` factories reject a
        zero length or depth, so the disc and the rectangle are Drake's ``UnitInertia`` factories with a zero
        extent along z (they raise only for a negative one), made a spatial inertia of mass m about
        its centre of mass by Drake's constructor ``SpatialInertia(m, 0, G)`` (its validity check on):
        ``UnitInertia.SolidCylinder(r, 0, z)`` is G = (r²/4, r²/4, r²/2) m², so I_xx = I_yy = m·r²/4 and
        I_zz = m·r²/2; ``UnitInertia.SolidBox(a, b, 0)`` is G = (b²/12, a²/12, (a² + b²)/12) m², so
        I_xx = m·b²/12, I_yy = m·a²/12, I_zz = m·(a² + b²)/12.  All moments are read back from Drake's
        object (``CalcRotationalInertia``).
        """
        from pydrake.multibody.tree import SpatialInertia, UnitInertia

        p = request.params
        shape, m = p["shape"], float(p["mass"])
        if shape in NO_SUCH_SHAPE:
            raise Unsupported(NO_SUCH_SHAPE[shape])
        z = np.array([0.0, 0.0, 1.0])
        lamina = None  # a lamina's (…WithMass call that rejects it, geometry shape, zero extent)
        if shape == "sphere":
            call, M = "SpatialInertia.SolidSphereWithMass(m, r)", SpatialInertia.SolidSphereWithMass(m, p["radius"])
        elif shape == "shell":
            call, M = "SpatialInertia.HollowSphereWithMass(m, r)", SpatialInertia.HollowSphereWithMass(m, p["radius"])
        elif shape == "box":
            call, M = "SpatialInertia.SolidBoxWithMass(m, a, b, c)", SpatialInertia.SolidBoxWithMass(m, *p["size"])
        elif shape == "cylinder":
            call = "SpatialInertia.SolidCylinderWithMass(m, r, l, z)"
            M = SpatialInertia.SolidCylinderWithMass(m, p["radius"], p["length"], z)
        elif shape == "capsule":
            call = "SpatialInertia.SolidCapsuleWithMass(m, r, l, z)"
            M = SpatialInertia.SolidCapsuleWithMass(m, p["radius"], p["length"], z)
        elif shape == "rod":
            call, M = "SpatialInertia.ThinRodWithMass(m, l, z)", SpatialInertia.ThinRodWithMass(m, p["length"], z)
        elif shape == "disc":
            call = "SpatialInertia(m, 0, UnitInertia.SolidCylinder(r, 0, z))"
            M = SpatialInertia(m, np.zeros(3), UnitInertia.SolidCylinder(float(p["radius"]), 0.0, z))
            lamina = ("SpatialInertia.SolidCylinderWithMass(m, r, 0, z)", "Cylinder(r, 0)", "length")
        elif shape == "rectangle":
            a, b = (float(x) for x in p["size"])
            call = "SpatialInertia(m, 0, UnitInertia.SolidBox(a, b, 0))"
            M = SpatialInertia(m, np.zeros(3), UnitInertia.SolidBox(a, b, 0.0))
            lamina = ("SpatialInertia.SolidBoxWithMass(m, a, b, 0)", "Box(a, b, 0)", "depth")
        else:
            raise Unsupported(f"no Drake SpatialInertia factory for the shape {shape!r}")
        tensor = M.CalcRotationalInertia().CopyToFullMatrix3()
        off = float(np.max(np.abs(tensor - np.diag(np.diag(tensor)))))
        notes = [(f"{call}: the rotational inertia about the centre of mass (get_com = {M.get_com().tolist()}),"
                  f" largest off-diagonal entry {off:g} kg·m²")]
        cfg = {"inertia": Setting(call, None, "Drake's own SpatialInertia factory for the shape, the"
                                              " scenario's mass and dimensions")}
        if lamina is not None:
            rejected, geometry, extent = lamina
            cfg["inertia"] = Setting(call, None, "Drake's own UnitInertia factory for the shape with no"
                                                 " extent along z, scaled by the scenario's mass in Drake's"
                                                 " SpatialInertia constructor (validity check on)")
            cfg[f"inertia.{extent}"] = Setting(0.0, None, f"a lamina: the {extent} along z is exactly 0 (no"
                                                          " thickness to choose), which UnitInertia accepts")
            notes.append(f"Drake's {rejected} raises RuntimeError for a {extent} of 0 (\"not positive"
                         f" and finite\"), and its geometry shape {geometry} raises SystemExit (uncaught, it"
                         " ends the process), so neither is called; UnitInertia's factory accepts the zero"
                         " extent and gives the lamina's in-plane moments, I_xx + I_yy = I_zz")
        return self.result(request, {"inertia_diagonal": np.diag(tensor).tolist()}, config=cfg, notes=notes)
