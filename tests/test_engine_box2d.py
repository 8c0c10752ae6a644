"""Box2D cells: each asserts what theory predicts for Box2D's scheme and arithmetic, with the tolerance
derived where it is used.  The adapter and its settings are described in ``adapters/box2d_adapter.py``
and ``docs/engines/box2d.md``.

Box2D (``b2Island::Solve``) updates velocities first and then moves positions with the new velocity: the
slides' semi-implicit Euler, local error (+½a dt², −½ȧ dt²) (``comparisons.theory.SCHEMES``).  It does so
in float32, so every bound here adds float32 rounding, u = 2⁻²⁴ per operation, to the scheme's own
error.  A first-order rounding bound propagates each step's local rounding bound through the scheme's
linearised step; the local bounds count the float32 operations of Box2D's code on the way (each count
is given where it is used).  The findings (float32 precision, b2_velocityThreshold, b2_maxTranslation)
are strict xfails with their numbers.
"""

from __future__ import annotations

import math
import platform

import numpy as np
import pytest

Box2D = pytest.importorskip("Box2D")

from adapters import box2d_adapter as b2a  # noqa: E402
from adapters.common import BounceTracker, thrusters_on_at  # noqa: E402
from comparisons import theory  # noqa: E402
from comparisons.run import run_case  # noqa: E402
from engine_support import check_cell  # noqa: E402
from pbm import scenario as catalog  # noqa: E402
from pbm.registry import get as get_engine  # noqa: E402

pytestmark = pytest.mark.engine

ENGINE = b2a.Box2DEngine()
U = 2.0**-24  # float32 unit roundoff: one rounding changes a value by at most this relative amount
F32 = np.float32

#: what Box2D refuses (docs/engines/box2d.md): the 3D models and solids (planar), a thin ring and a rod
REFUSED_MODELS = {"particle_system": "planar", "rigid_body_3d": "planar"}
REFUSED_SHAPES = {"sphere": "planar", "cylinder": "planar", "capsule": "planar", "shell": "planar",
                  "ring": "no thin ring", "rod": "no massive segment"}
RIGID = ["hovercraft_straight", "hovercraft_turn", "constant_torque_spin"]


def _run(scenario: str, dt: float | None = None, duration: float | None = None,
         overrides: dict | None = None):
    """(request, result) straight from the adapter, without evaluating a truth."""
    req = catalog.get(scenario).request(dt=dt, duration=duration, overrides=overrides)
    return req, ENGINE.run(req)


def _failed(rec: dict) -> list:
    return [(c["metric"], c["value"], c["bound"]) for c in rec["checks"] if not c["passed"]]


# -- what Box2D can and cannot run ---------------------------------------------------------------


@pytest.mark.parametrize("scenario", sorted(catalog.catalog()))
def test_each_cell_runs_or_says_why(scenario):
    """tests/engine_support.py: refused in one line (the formula models by their spec's note, the 3D models
    and the shapes above), or it runs."""
    check_cell(ENGINE, scenario, by_model=REFUSED_MODELS, by_shape=REFUSED_SHAPES)


def test_a_z_component_is_refused_with_the_reason():
    rec = run_case("free_fall", ENGINE, overrides={"v0": [0.0, 3.0, 1.0]})
    assert rec["status"] == "unsupported" and rec["reason"] == "Box2D is planar: v0 has a z component (1)"


def test_without_box2d_every_cell_says_so_and_nothing_fails(monkeypatch):
    """On a machine where `pip install box2d` failed, the adapter still imports: every cell is unsupported
    with the install sentence (``pbm list``, ``pbm run``, the report show it), and a run is refused, not a
    crash.  A fresh copy of the module is loaded with Box2D made unimportable."""
    import importlib.util

    monkeypatch.setitem(__import__("sys").modules, "Box2D", None)  # `import Box2D` now raises ImportError
    spec = importlib.util.spec_from_file_location("adapters._box2d_missing", b2a.__file__)
    missing = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(missing)
    impl = missing.Box2DEngine()
    assert missing.Box2D is None and impl.version() == "Box2D: not installed"
    for sc in catalog.catalog().values():
        why = impl.supports(sc.model, sc.name)
        assert why is not None and why.startswith("Box2D is not installed") and "pip install box2d" in why
    rec = run_case("free_fall", impl)
    assert rec["status"] == "unsupported" and rec["reason"].startswith("Box2D is not installed")


def test_version_settings_and_timing_are_reported():
    req, res = _run("bouncing_ball", duration=0.5)
    assert res.engine == "box2d" and res.engine_version.startswith(f"Box2D {Box2D.__version__} ")
    cfg = res.config
    assert cfg["world.gravity"].value == [0.0, -9.8] and cfg["world.gravity"].default == [0.0, -10.0]
    assert cfg["world.SetAllowSleeping"].value is False and cfg["world.SetAllowSleeping"].default is True
    assert cfg["Step.velocityIterations"].value == 8 and cfg["Step.positionIterations"].value == 3
    assert cfg["ball.restitution"].value == 0.9 and cfg["ball.friction"].value == 0.0
    assert res.steps == req.steps == 500 and res.wall_s > 0
    assert any("semi-implicit Euler" in n and "float32" in n for n in res.notes)
    assert any("b2_velocityThreshold = 1 m/s" in n for n in res.notes)
    assert any("b2_linearSlop = 0.005 m" in n for n in res.notes)
    assert any("b2_maxTranslation = 2 m per step" in n and "stays below it" in n for n in res.notes)
    # what the adapter leaves alone is Box2D's default, and not listed as changed
    world = Box2D.b2World()
    assert world.warmStarting and world.continuousPhysics and not world.subStepping
    assert not ({"world.warmStarting", "world.continuousPhysics"} & set(cfg))
    # the settings the adapter writes are the ones Box2D reads back
    world = b2a._world((0.0, -9.8))
    assert world.GetAllowSleeping() is False and tuple(world.gravity) == pytest.approx((0.0, -9.8))


def test_rigid_body_mass_data_is_the_scenarios():
    req = catalog.get("constant_torque_spin").request()
    world = b2a._world((0.0, 0.0))
    body = world.CreateDynamicBody()
    body.massData = Box2D.b2MassData(mass=req.params["mass"], center=(0.0, 0.0), I=req.params["inertia"])
    # 1 kg and 2 kg·m²: exact in float32
    assert (body.mass, body.inertia) == (req.params["mass"], req.params["inertia"])
    cfg = ENGINE.run(req).config["body.massData"]
    assert cfg.value == {"mass": 1.0, "I": 2.0} and cfg.default == {"mass": 1.0, "I": 0.0}


def test_sleeping_is_off_through_set_allow_sleeping_not_do_sleep():
    """A body at 5 mm/s (below b2_linearSleepTolerance 0.01 m/s) with no force falls asleep after
    b2_timeToSleep = 0.5 s and its velocity is zeroed — also when the world was made with pybox2d's
    ``doSleep=False``, which only sets a Python attribute.  The adapter's world (``SetAllowSleeping(False)``)
    keeps it moving: x(2 s) = 5 mm/s × 2 s, to float32 rounding (2000 additions of ≤ u·|x| each)."""
    def coast(world) -> tuple[float, float]:
        body = world.CreateDynamicBody(position=(0.0, 0.0), linearVelocity=(0.005, 0.0))
        for _ in range(2000):
            world.Step(1e-3, 8, 3)
        return float(body.position[0]), float(body.linearVelocity[0])

    x, v = coast(Box2D.b2World(gravity=(0.0, 0.0), doSleep=False))
    assert v == 0.0 and 0.005 * 0.5 <= x <= 0.005 * (0.5 + 2e-3)  # asleep after 0.5 s (+ a step)
    x, v = coast(b2a._world((0.0, 0.0)))
    assert v > 0 and abs(x - 0.01) <= 2000 * U * (0.01 + 2 * 1e-3 * 0.005) + 2 * U * 0.01


def test_two_fresh_runs_are_bitwise_equal():
    a = _run("hovercraft_turn", duration=1.0)[1]
    b = _run("hovercraft_turn", duration=1.0)[1]
    assert a.values == b.values and a.trajectory == b.trajectory


# -- free fall: semi-implicit Euler in float32 -----------------------------------------------------


def _exact_parabola(req):
    p, t = req.params, req.sample_times()[:, None]
    g, x0, v0 = (np.asarray(p[k], dtype=float) for k in ("g", "x0", "v0"))
    return x0 + v0 * t + 0.5 * g * t * t, v0 + g * t, g


def float32_bound_free_fall(req) -> tuple[np.ndarray, np.ndarray]:
    """First-order bound (k samples × 3) on |Box2D − the float64 semi-implicit recurrence| in position and
    velocity at the sample steps.  Step k of b2Island::Solve: v_k = v_{k−1} + h·g rounds the product
    (h, g themselves rounded to float32: 3 roundings on h|g|) and the sum (u|v_k|); x_k = x_{k−1} + h·v_k
    rounds the product (h rounded: 2 on h|v_k|) and the sum (u|x_k|).  A velocity perturbation at step k
    enters x_k … x_n, h each time:
    B_x(n) = Σ_{k≤n} δx_k + h Σ_{k≤n} (n − k + 1) δv_k,  B_v(n) = Σ_{k≤n} δv_k."""
    p, h, n = req.params, req.dt, req.steps
    g, x0, v0 = (np.asarray(p[k], dtype=float) for k in ("g", "x0", "v0"))
    k = np.arange(1, n + 1)[:, None]
    v = v0 + g * h * k
    x = x0 + v0 * h * k + g * h * h * k * (k + 1) / 2
    dv = U * (np.abs(v) + 3 * h * np.abs(g))
    dx = U * (np.abs(x) + 2 * h * np.abs(v))
    bx = np.cumsum(dx, axis=0) + h * np.cumsum(np.cumsum(dv, axis=0), axis=0)
    bv = np.cumsum(dv, axis=0)
    zero = np.zeros((1, 3))
    idx = req.sample_steps()
    return np.vstack([zero, bx])[idx], np.vstack([zero, bv])[idx]


@pytest.mark.parametrize("scenario", ["free_fall", "projectile"])
def test_free_fall_is_half_g_t_dt_below_the_parabola_to_float32_rounding(scenario):
    """Semi-implicit Euler: x_n = x₀ + v₀t + ½gt² + ½g·t·dt, i.e. ½|g|·t·dt *below* the parabola at every
    sample time (pymunk's explicit Euler: as much above), and v_n = v₀ + g·t exactly — here up to the
    float32 rounding bound of :func:`float32_bound_free_fall` (1.2e-4 m and 1.7e-4 m/s for free fall; the sign
    test needs it below ½|g|·t·dt = 4.9e-3 m)."""
    req, res = _run(scenario)
    exact_x, exact_v, g = _exact_parabola(req)
    t = req.sample_times()[:, None]
    bx, bv = float32_bound_free_fall(req)
    err = np.asarray(res.trajectory["position"]) - exact_x
    assert np.all(np.abs(err - 0.5 * g * t * req.dt) <= bx)
    assert np.all(np.abs(np.asarray(res.trajectory["velocity"]) - exact_v) <= bv)
    assert bx[-1, 1] < 0.5 * abs(g[1]) * req.duration * req.dt / 10  # the bound cannot hide the sign
    assert err[-1, 1] < 0  # below the parabola: the slides' sign
    assert res.values["final_position"][2] == 0.0


def float32_recurrence(req) -> tuple[np.ndarray, np.ndarray]:
    """b2Island::Solve for one body under gravity, in numpy float32, in Box2D's order of operations:
    v += h·(1·g + invMass·0); v *= clamp(1 − h·0, 0, 1); c += h·v (sampled at the request's steps)."""
    p = req.params
    h = F32(req.dt)
    g = np.asarray(p["g"][:2], dtype=F32)
    v = np.asarray(p["v0"][:2], dtype=F32)
    c = np.asarray(p["x0"][:2], dtype=F32)
    xs, vs, samples = [c.copy()], [v.copy()], set(req.sample_steps())
    for k in range(1, req.steps + 1):
        v = v + h * g
        c = c + h * v
        if k in samples:
            xs.append(c.copy())
            vs.append(v.copy())
    return np.asarray(xs, dtype=float), np.asarray(vs, dtype=float)


@pytest.mark.skipif(platform.machine().lower() not in ("x86_64", "amd64"),
                    reason="bit-for-bit float32 needs SSE arithmetic without fused multiply-add (x86-64)")
@pytest.mark.parametrize("scenario", ["free_fall", "projectile"])
def test_the_free_fall_error_is_float32_bit_for_bit(scenario):
    """Why free fall ends −4.8852e-3 m off the parabola and not −4.9000e-3: Box2D *is* the float32
    semi-implicit recurrence, bit for bit at every sample (no damping: v·1; no clamping: h·|v| ≤ 6.8e-3 m ≪
    b2_maxTranslation 2 m).  The float64 recurrence is the slides' −4.9000e-3; the two differ by far more
    than float64 rounding (4ε per operation per step) and by no more than the float32 bound."""
    req, res = _run(scenario)
    xs32, vs32 = float32_recurrence(req)
    got_x = np.asarray(res.trajectory["position"])[:, :2]
    got_v = np.asarray(res.trajectory["velocity"])[:, :2]
    assert np.array_equal(got_x, xs32) and np.array_equal(got_v, vs32)
    exact_x, exact_v, g = _exact_parabola(req)
    t = req.sample_times()[:, None]
    x64 = (exact_x + 0.5 * g * t * req.dt)[:, :2]  # the float64 recurrence, in closed form
    gap = np.abs(got_x - x64).max()
    bx, _ = float32_bound_free_fall(req)
    assert theory.roundoff(req.steps, 10.0) * 1e4 < gap <= bx[:, :2].max()
    assert max(math.hypot(*v) for v in got_v) * req.dt < b2a.MAX_TRANSLATION / 100


@pytest.mark.xfail(strict=True, reason=(
    "float32: Box2D's velocity after 1 s of free fall is 3.27e-5 m/s off v₀ + g·t (projectile 4.13e-5), where"
    " semi-implicit Euler in double precision is exact to the record's rounding bound 7.3e-12 m/s; the"
    " position is 1.48e-5 m nearer the parabola than the slides' ½|g|·t·dt (−4.8852e-3 instead of"
    " −4.9000e-3 m)"))
@pytest.mark.parametrize("scenario", ["free_fall", "projectile"])
def test_free_fall_record_passes(scenario):
    rec = run_case(scenario, ENGINE, trajectories=False)
    assert rec["status"] == "ok" and rec["passed"], _failed(rec)


# -- b2_maxTranslation: 2 m per step ---------------------------------------------------------------

FAST = {"v0": [0.0, 70.0, 0.0]}  # 70 m/s at dt = 1/30 s: 2.33 m per step
DT_COARSE = 1.0 / 30.0


def test_a_body_faster_than_2_m_per_step_is_slowed_to_it():
    """b2Island::Solve scales v to b2_maxTranslation/dt when |h·v| > 2 m, after the velocity update: the
    first step ends at 2/dt = 60 m/s (not 70 − 9.8/30 = 69.67), to float32 rounding of the ratio and the
    product (a few u on 60 m/s); the next ones are slower than 60 m/s and go on unclamped."""
    req, res = _run("free_fall", dt=DT_COARSE, duration=3 * DT_COARSE, overrides=FAST)
    vy = [v[1] for v in res.trajectory["velocity"]]
    assert abs(vy[1] - b2a.MAX_TRANSLATION / DT_COARSE) <= 8 * U * 60.0
    assert vy[2] == pytest.approx(vy[1] - 9.8 * DT_COARSE, abs=8 * U * 60.0)
    assert "reached it: the velocities are clamped" in res.notes[-1]


@pytest.mark.xfail(strict=True, reason=(
    "b2_maxTranslation = 2 m per step (compile-time): free fall launched at 70 m/s with dt = 1/30 s is"
    " slowed to 60 m/s in its first step and ends 1 s later at 50.53 m/s, 56.26 m, against the parabola's"
    " 60.2 m/s, 66.1 m"))
def test_a_fast_throw_at_a_coarse_step_passes():
    rec = run_case("free_fall", ENGINE, dt=DT_COARSE, overrides=FAST, trajectories=False)
    assert rec["status"] == "ok" and rec["passed"], _failed(rec)


# -- the bouncing ball -------------------------------------------------------------------------------


@pytest.mark.parametrize("dt", [1e-3, 5e-4])
def test_bounce_apexes_follow_e(dt):
    """Apex n against e^(2n)·h₀ within 2n·v₁·dt (the bounce truth: the impact found up to one step late,
    ≤ v₁·dt in position, and the rebound speed off by ≤ g·dt, ≤ v₁·dt in apex, per bounce), checked apex by
    apex; impact times within the record's bound.  Box2D's restitution is max(e, 0) = e."""
    rec = run_case("bouncing_ball", ENGINE, dt=dt, trajectories=False)
    assert rec["status"] == "ok" and rec["passed"], _failed(rec)
    p = catalog.get("bouncing_ball").request(dt=dt).params
    v1 = math.sqrt(2 * 9.8 * p["x0"][1])
    got, want = np.asarray(rec["values"]["apex_heights"]), np.asarray(rec["truth"]["apex_heights"])
    assert len(got) == p["n_apex"] == len(want)
    n = np.arange(1, len(want) + 1)
    assert np.all(np.abs(got - want) <= 2 * n * v1 * dt)


def _drop(h0: float, duration: float = 1.0):
    return _run("bouncing_ball", duration=duration, overrides={"x0": [0.0, h0, 0.0]})


def test_an_impact_slower_than_the_velocity_threshold_does_not_bounce():
    """Dropped from 4 cm the ball hits at √(2g·0.04) = 0.885 m/s, and the contact is solved at most two
    velocity updates later, ≤ 0.885 + 2g·dt = 0.905 m/s: below b2_velocityThreshold = 1 m/s, so Box2D
    sets no restitution bias and the ball stops dead — no rebound, velocity 0, resting in the ground by
    less than b2_linearSlop (it landed at ≤ 0.905 m/s × dt = 0.9 mm, which the position solver leaves)."""
    req, res = _drop(0.04)
    assert res.values["impact_times"] == [] and res.values["apex_heights"] == []
    assert res.values["final_velocity"] == [0.0, 0.0, 0.0]
    assert -b2a.LINEAR_SLOP <= res.values["final_position"][1] < 0


def test_an_impact_faster_than_the_threshold_bounces_once_then_stops():
    """From 6 cm: impact 1.084 m/s > 1 m/s, rebound e·1.084 = 0.976 m/s, apex e²·h₀ = 0.0486 m within the
    first-bounce bound 2·v₁·dt; the next impact is at ≤ 0.976 + 2g·dt = 0.996 m/s < 1 m/s: no second
    bounce."""
    req, res = _drop(0.06)
    v1 = math.sqrt(2 * 9.8 * 0.06)
    (apex,) = res.values["apex_heights"]
    assert abs(apex - 0.81 * 0.06) <= 2 * v1 * req.dt
    assert len(res.values["impact_times"]) == 1 and res.values["final_velocity"][1] == 0.0


@pytest.mark.xfail(strict=True, reason=(
    "b2_velocityThreshold = 1 m/s (compile-time): a ball dropped from 4 cm hits at 0.885 m/s and does not"
    " bounce at all (no apex, no impact recorded), where e = 0.9 gives apexes 3.24 cm, 2.62 cm, …"))
def test_a_slow_drop_record_passes():
    rec = run_case("bouncing_ball", ENGINE, overrides={"x0": [0.0, 0.04, 0.0]}, duration=1.0,
                   trajectories=False)
    assert rec["status"] == "ok" and rec["passed"], _failed(rec)


def test_a_resting_ball_keeps_an_overlap_inside_the_linear_slop():
    """The position solver pushes out only overlap beyond b2_linearSlop = 5 mm (C = 0.2·(s + slop), ≤ 0), so
    once the bounces end below 1 m/s the ball rests where it landed: inside the ground by less than the
    slop, at rest (measured: lowest point −0.84 mm after 12 s)."""
    req, res = _run("hard_bounce_to_rest")
    y = res.values["final_position"][1]
    assert -b2a.LINEAR_SLOP <= y < 0 and res.values["final_velocity"] == [0.0, 0.0, 0.0]


def test_the_polygon_skin_is_part_of_the_collision_surface():
    """Why the adapter's ground face is at y = −b2_polygonRadius: a polygon's collision surface is its face
    plus a 10 mm skin.  With the face at y = 0, the contact is solved once the gap to the face is ≤ the skin,
    and the gap shrank by ≤ (v₁ + g·dt)·dt in the step before: the ball turns with its lowest point between
    skin − (v₁ + g·dt)·dt and skin above the face, never touching it."""
    dt, r, e, h0 = 1e-3, 0.05, 0.9, 1.0
    world = b2a._world((0.0, -9.8))
    world.CreateStaticBody().CreatePolygonFixture(vertices=[(-5, -10), (5, -10), (5, 0), (-5, 0)])
    body = world.CreateDynamicBody(position=(0.0, h0 + r))
    body.CreateCircleFixture(radius=r, density=1.0, restitution=e, friction=0.0)
    lowest = math.inf
    for _ in range(600):  # past the first impact (0.45 s), before the second (1.25 s)
        world.Step(dt, 8, 3)
        lowest = min(lowest, float(body.position[1]) - r)
    v1 = math.sqrt(2 * 9.8 * h0)
    assert b2a.POLYGON_RADIUS - (v1 + 9.8 * dt) * dt <= lowest <= b2a.POLYGON_RADIUS


def test_iterations_do_not_change_the_bounce():
    """One ball, one contact point: the second velocity iteration finds the constraint solved, and the
    position solver has no overlap beyond the slop to correct, so 2/0, 8/3 (the adapter's), 20/10
    iterations and warm starting off give the same apexes bit for bit — the counts are not a hidden tuning.
    A single velocity iteration leaves the float32 rounding of the first impulse (≤ 8 roundings on |v| ≤ v₁,
    ≤ 8u·v₁²/g in apex per bounce so far)."""
    def apexes(vi: int, pi: int, warm: bool = True) -> list[float]:
        world = b2a._world((0.0, -9.8))
        world.warmStarting = warm
        top = -b2a.POLYGON_RADIUS
        ground = [(-5, top - 10), (5, top - 10), (5, top), (-5, top)]
        world.CreateStaticBody().CreatePolygonFixture(vertices=ground)
        body = world.CreateDynamicBody(position=(0.0, 1.05))
        body.CreateCircleFixture(radius=0.05, density=1.0, restitution=0.9, friction=0.0)
        track = BounceTracker(1.0, 0.0)
        for k in range(1, 2001):
            world.Step(1e-3, vi, pi)
            track.update(k * 1e-3, float(body.position[1]) - 0.05, float(body.linearVelocity[1]))
        return track.apex_heights

    base = apexes(8, 3)
    assert len(base) >= 2 and apexes(2, 0) == base == apexes(20, 10) == apexes(8, 3, warm=False)
    one = np.abs(np.asarray(apexes(1, 1)) - base)
    v1 = math.sqrt(2 * 9.8 * 1.0)
    assert np.all(one <= np.arange(1, len(base) + 1) * 8 * U * v1 * v1 / 9.8)


# -- the 2D rigid body ---------------------------------------------------------------------------------

C_F = 16  # roundings on h·F/m (≤ 5 thrusters and drag): R(Ω)f 4 (sinf/cosf ≤ 1 ulp each, 2 products,
#           1 sum), ≤ 6 sums into m_force, drag −k·v to float32 1, 1/m and m 2, ·invMass 1, ·h 1, h 1
C_T = 24  # roundings on h·τ/I: world point p + R r 5 (on |x| + |r|), minus the centre 1, cross 3, ≤ 7 sums
#           into m_torque, τ₀ − k·ω to float32 1, h·invI·τ 2, 1/I and I 2, h 1, plus 2 of slack for the √2
#           between a vector's component bound and its norm


def float32_bound_rigid2d(req) -> tuple[np.ndarray, np.ndarray]:
    """(the float64 semi-implicit hovercraft's final state, a first-order bound on |Box2D − it|), both in
    (x, y, Ω, vx, vy, ω).  Each step's local rounding bound δ_k (float32 rounding of v + h·F/m, ω + h·τ/I,
    x + h·v, Ω + h·ω with the operation counts C_F and C_T above) is carried to the final step by the
    step's Jacobian in absolute value, |Φ(N, k)| ≤ |A_{N−1}|⋯|A_{k+1}|, so B = Σ_k |Φ(N, k)| δ_k."""
    p, h = req.params, req.dt
    m, inertia, kd, tau0 = float(p["mass"]), float(p["inertia"]), float(p["kd"]), float(p["applied_torque"])
    table = [(t["name"], np.asarray(t["position"], float), np.asarray(t["force"], float))
             for t in p["thrusters"]]
    x, v = np.asarray(p["x0"], float), np.asarray(p["v0"], float)
    ang, w = float(p["angle0"]), float(p["omega0"])
    jacobians, local = [], []
    rv, rw = 1 - h * kd / m, 1 - h * kd / inertia
    for k in range(req.steps):
        on = thrusters_on_at(p["schedule"], k * h)
        c, s = math.cos(ang), math.sin(ang)
        f_body = sum((f for name, _, f in table if name in on), np.zeros(2))
        tau = tau0 + sum(r[0] * f[1] - r[1] * f[0] for name, r, f in table if name in on)
        arm = sum(np.linalg.norm(f) * (np.linalg.norm(x) + np.linalg.norm(r))
                  for name, r, f in table if name in on)
        force = np.array([c * f_body[0] - s * f_body[1], s * f_body[0] + c * f_body[1]]) - kd * v
        dforce = np.array([-s * f_body[0] - c * f_body[1], c * f_body[0] - s * f_body[1]])  # ∂(R f)/∂Ω
        v_new = v + h * force / m
        w_new = w + h * (tau - kd * w) / inertia
        x_new, ang_new = x + h * v_new, ang + h * w_new
        a = np.zeros((6, 6))
        a[3:5, 3:5], a[3:5, 2], a[5, 5] = rv * np.eye(2), h / m * dforce, rw
        a[0:2, 0:2], a[0:2, 3:5], a[0:2, 2] = np.eye(2), h * rv * np.eye(2), h * h / m * dforce
        a[2, 2], a[2, 5] = 1.0, h * rw
        d = np.zeros(6)
        d[3:5] = U * (np.abs(v_new) + C_F * h * (np.linalg.norm(f_body) + kd * np.linalg.norm(v)) / m)
        d[5] = U * (abs(w_new) + C_T * h * (abs(tau) + arm + kd * abs(w)) / inertia)
        d[0:2] = U * (np.abs(x_new) + 2 * h * np.abs(v_new)) + h * d[3:5]  # the v rounding moves x this step
        d[2] = U * (abs(ang_new) + 2 * h * abs(w_new)) + h * d[5]
        jacobians.append(np.abs(a))
        local.append(d)
        x, v, ang, w = x_new, v_new, ang_new, w_new
    bound, prop = np.zeros(6), np.eye(6)
    for a, d in zip(reversed(jacobians), reversed(local)):
        bound += prop @ d
        prop = prop @ a
    return np.array([*x, ang, *v, w]), bound


def _final_state(values: dict) -> np.ndarray:
    return np.array([*values["final_position"][:2], values["final_angle"], *values["final_velocity"][:2],
                     values["final_angular_velocity"]])


@pytest.mark.parametrize("scenario", RIGID)
def test_rigid_body_is_the_slides_scheme_to_float32_rounding(scenario):
    """Box2D and the reference run the same recurrence (semi-implicit Euler, forces from the step's start
    state): their final states differ only by Box2D's float32 rounding, bounded by
    :func:`float32_bound_rigid2d`; the independent float64 loop there equals the reference to float64
    rounding.  At dt = 1e-2 the rounding bound (∝ steps) is far below the gap between the schemes (∝ dt):
    pymunk's explicit Euler is outside it, so this test tells the schemes apart."""
    req = catalog.get(scenario).request(dt=1e-2)
    slides, bound = float32_bound_rigid2d(req)
    ref = _final_state(get_engine("reference").run(req).values)
    assert np.abs(ref - slides).max() <= theory.roundoff(req.steps, float(np.abs(slides).max()))
    box2d = _final_state(ENGINE.run(req).values)
    assert np.all(np.abs(box2d - ref) <= bound), (np.abs(box2d - ref), bound)
    explicit = _final_state(get_engine("pymunk").run(req).values)
    assert np.any(np.abs(explicit - ref) > 10 * bound)


@pytest.mark.parametrize("scenario", RIGID)
def test_rigid_body_records_pass(scenario):
    """At the scenarios' dt = 1e-3 Box2D's error is the semi-implicit scheme's, inside the records' bounds
    (1.25·dt·|e₁| plus rounding); float32 adds ≤ 3.1e-5 m here (measured against the reference)."""
    rec = run_case(scenario, ENGINE, trajectories=False)
    assert rec["status"] == "ok" and rec["passed"], _failed(rec)


@pytest.mark.xfail(strict=True, reason=(
    "float32 floor: at dt = 1e-4 hovercraft_straight's position error peaks at 1.14e-3 m (the reference:"
    " 3.9e-4), over the record's bound 4.9e-4 m — 1e5 additions of v·dt ≈ 4e-4 m to y ≈ 30 m, whose float32"
    " spacing is 1.9e-6 m, round the same way step after step"))
def test_straight_run_record_passes_at_a_fine_step():
    rec = run_case("hovercraft_straight", ENGINE, dt=1e-4, trajectories=False)
    assert rec["status"] == "ok" and rec["passed"], _failed(rec)


# -- inertia from Box2D's own mass data ----------------------------------------------------------------

#: roundings (float32) from the scenario's numbers to body.inertia, per shape (γ_k = k·u/(1 − k·u) bounds
#: the relative error of k roundings of non-negative terms, Higham §3.1):
#: disc: density 1, r 4 (it enters as r⁴), ρ·π·r·r 3, π in float32 1, 0.5·r·r 1, mass·(…) 1 → 11;
#: rectangle: density 1, a/2 and b/2 3 each (I ∝ hx·hy·(hx² + hy²)), b2PolygonShape::ComputeMass 13
#: (cross product 2, ¼·(1/3)·D 2, the x² and y² integrals 4, their product 1, 3 sums over the 4 triangles,
#: density·I 1; the centroid terms are exactly 0 for a centred box) → 20.  The disc's and the rectangle's
#: in-plane moments are halves of such an I_zz (the disc's own, a b×b and an a×a square's): exact halvings.
ROUNDINGS = {"disc": 11, "rectangle": 20, "box": 20}


@pytest.mark.parametrize("scenario", ["inertia_disc", "inertia_rectangle", "inertia_box"])
def test_inertia_from_box2d_mass_data_is_the_closed_form_to_float32(scenario):
    """body.inertia of Box2D's own circle and polygon mass data (about the centre of mass) against the
    closed form, within γ_k of float32 for the k roundings counted in ROUNDINGS (each principal moment of
    the box is a rectangle's; the laminae's in-plane moments are halves of a disc's or a square's I_zz)."""
    rec = run_case(scenario, ENGINE)
    assert rec["status"] == "ok"
    k = ROUNDINGS[rec["params"]["shape"]]
    assert rec["metrics"]["inertia_rel_error_max"] <= k * U / (1 - k * U)
    assert "body.inertia" in rec["notes"][0]


def test_inertia_is_read_about_the_centre_of_mass():
    """body.inertia is about the body origin; the adapter subtracts mass·|localCenter|².  A disc centred at
    (0.3, 0) reads m(½r² + 0.3²) from Box2D, and the adapter's arithmetic brings it back to ½mr²."""
    world = b2a._world((0.0, 0.0))
    body = world.CreateDynamicBody()
    body.CreateFixture(shape=Box2D.b2CircleShape(radius=0.5, pos=(0.3, 0.0)), density=2.0 / (math.pi * 0.25))
    m, c = float(body.mass), body.localCenter
    assert float(body.inertia) == pytest.approx(m * (0.125 + 0.09), rel=16 * U)
    centred = float(body.inertia) - m * (float(c[0]) ** 2 + float(c[1]) ** 2)
    assert centred == pytest.approx(0.5 * m * 0.25, rel=32 * U)


@pytest.mark.xfail(strict=True, reason=(
    "float32: Box2D's polygon mass data gives the rectangle's moments to 9.2e-8 and the box's to 1.6e-7"
    " (relative to the largest), over the record's double-precision bound 1e-12"))
@pytest.mark.parametrize("scenario", ["inertia_rectangle", "inertia_box"])
def test_polygon_inertia_records_pass(scenario):
    rec = run_case(scenario, ENGINE)
    assert rec["status"] == "ok" and rec["passed"], _failed(rec)
