"""pymunk cells: each asserts what theory predicts for pymunk's scheme, with the tolerance derived where
it is used.  The adapter and its settings are described in ``adapters/pymunk_adapter.py`` and
``docs/engines/pymunk.md``.

pymunk (Chipmunk2D) moves positions with the old velocity, then updates velocities with the forces
accumulated before the step: on force laws evaluated by the adapter before the step, that is explicit
Euler, x' = x + v dt, v' = v + a(x, v) dt, whose local error is (−½a dt², −½ȧ dt²)
(``comparisons.theory.SCHEMES["explicit_euler"]``); the slides' semi-implicit Euler has (+½a, −½ȧ).
"""

from __future__ import annotations

import numpy as np
import pytest

pymunk = pytest.importorskip("pymunk")

from comparisons import theory  # noqa: E402
from comparisons.evaluate import compute_truth  # noqa: E402
from comparisons.run import run_case  # noqa: E402
from engine_support import check_cell  # noqa: E402
from models import rigid_body_2d as rb2  # noqa: E402
from pbm import scenario as catalog  # noqa: E402
from pbm.errors import PbmError  # noqa: E402
from pbm.registry import get as get_engine  # noqa: E402
from reference_impl.rigid2d import rotation, thrusters_from, thrusters_on_at  # noqa: E402

pytestmark = pytest.mark.engine

#: what pymunk refuses because it is planar (docs/engines/pymunk.md): the 3D models and the solids' moments
PLANAR = "planar"
REFUSED_MODELS = {"particle_system": PLANAR, "rigid_body_3d": PLANAR}
REFUSED_SHAPES = {shape: PLANAR for shape in ("sphere", "cylinder", "capsule", "shell")}

#: ‖J‖∞ of the rigid-body ODE y = (x, y, Ω, vx, vy, ω): the v̇ rows have |∂(R(Ω)Σf)/∂Ω|/m ≤ 2 N/kg (two
#: 1 N engines at most on) plus k/m = 0.5 s⁻¹, the ω̇ row k/I ≤ 0.5 s⁻¹, the ẋ rows 1: ‖J‖∞ ≤ 2.5 s⁻¹.
RIGID2D_J = 2.5


def _run(
    scenario: str, dt: float | None = None, duration: float | None = None, overrides: dict | None = None
):
    """(request, result) straight from the adapter, without evaluating a truth."""
    req = catalog.get(scenario).request(dt=dt, duration=duration, overrides=overrides)
    return req, get_engine("pymunk").run(req)


def _remainder_allowance(dt: float, jac_norm: float) -> float:
    """ρ with |global error − dt·e₁| ≤ ρ·dt·|e₁|: comparisons.theory allows ρ = REMAINDER_ALLOWANCE − 1 = 0.25
    at dt·‖J‖ = 0.01, and the O(dt²) remainder relative to the O(dt) term grows linearly in dt·‖J‖."""
    return (theory.REMAINDER_ALLOWANCE - 1) * dt * jac_norm / 0.01


def rigid2d_leading_error(req, scheme: str) -> np.ndarray:
    """e₁(t) at the sample times for ``scheme`` on the scenario's rigid-body ODE (the truth's right-hand
    side, piecewise between engine switches): columns (x, y, Ω, vx, vy, ω)."""
    p = req.params
    y0 = np.array([*p["x0"], p["angle0"], *p["v0"], p["omega0"]], dtype=float)
    breaks = [a for a, _, _ in rb2.segments(p, req.duration)[1:]]

    def f(t, y):
        return rb2.rigid2d_rhs(p, rb2.on_at(p["schedule"], t))(t, y)

    return theory.leading_error(f, y0, req.sample_times(), n_pos=3, breakpoints=breaks, scheme=scheme)


def rigid2d_errors(req, res) -> dict[str, tuple[np.ndarray, slice]]:
    """(engine − truth) over the samples for each quantity, with the e₁ columns it compares against."""
    tr = compute_truth(catalog.get(req.scenario).truth, req)
    tj = res.trajectory
    return {
        "position": (np.asarray(tj["position"])[:, :2] - tr.series["position"][:, :2], slice(0, 2)),
        "angle": (np.asarray(tj["angle"])[:, None] - tr.series["angle"][:, None], slice(2, 3)),
        "velocity": (np.asarray(tj["velocity"])[:, :2] - tr.series["velocity"][:, :2], slice(3, 5)),
        "angular_velocity": (
            (np.asarray(tj["angular_velocity"]) - tr.series["angular_velocity"])[:, None],
            slice(5, 6),
        ),
    }


# -- what pymunk can and cannot run ------------------------------------------------------------


@pytest.mark.parametrize("scenario", sorted(catalog.catalog()))
def test_each_cell_runs_or_says_why(scenario):
    """tests/engine_support.py: refused in one line (the formula models by their spec's note, the 3D models
    and the solids as planar), or it runs."""
    check_cell(get_engine("pymunk"), scenario, by_model=REFUSED_MODELS, by_shape=REFUSED_SHAPES)


def test_a_z_component_is_refused_with_the_reason():
    rec = run_case("free_fall", "pymunk", overrides={"v0": [0.0, 3.0, 1.0]})
    assert rec["status"] == "unsupported" and rec["reason"] == "pymunk is planar: v0 has a z component (1)"


def test_bad_schedule_is_a_one_line_input_error():
    bad = [{"start": 0.0, "end": 1.0, "engines": ["WARP_DRIVE"]}]
    with pytest.raises(PbmError, match="unknown hovercraft thruster 'WARP_DRIVE'"):
        run_case("hovercraft_straight", "pymunk", overrides={"schedule": bad}, duration=0.1)


def test_version_settings_and_timing_are_reported():
    req, res = _run("bouncing_ball", duration=0.5)
    assert res.engine == "pymunk"
    assert res.engine_version == f"pymunk {pymunk.version} (chipmunk {pymunk.chipmunk_version})"
    assert res.config["space.gravity"].value == [0.0, -9.8] and res.config["space.gravity"].default == [
        0.0,
        0.0,
    ]
    assert res.config["ball.elasticity"].value == 0.9 and res.config["ground.elasticity"].value == 1.0
    assert res.steps == req.steps == 500 and res.wall_s > 0
    assert any("explicit Euler" in n for n in res.notes)
    # settings left at pymunk's defaults are not listed as changed
    space = pymunk.Space()
    assert space.damping == 1.0 and space.iterations == 10 and "space.damping" not in res.config


def test_two_fresh_runs_are_bitwise_equal():
    a = _run("hovercraft_turn", duration=1.0)[1]
    b = _run("hovercraft_turn", duration=1.0)[1]
    assert a.values == b.values and a.trajectory == b.trajectory


# -- free fall: pymunk's signature -------------------------------------------------------------


@pytest.mark.parametrize("scenario", ["free_fall", "projectile"])
def test_free_fall_is_half_g_t_dt_above_the_parabola(scenario):
    """Position first with the old velocity: x_n = x₀ + dt Σ_{k<n} v_k = x₀ + v₀t + g dt²·n(n−1)/2
    = parabola − ½g·t·dt, i.e. ½|g|·t·dt *above* it for g pointing down — at every sample time t.
    The velocity v_n = v₀ + g t_n is exact.  The bound is rounding only: 4ε per operation per step on
    the largest magnitude (comparisons.theory.roundoff)."""
    req, res = _run(scenario)
    p, dt = req.params, req.dt
    g, x0, v0 = (np.asarray(p[k], dtype=float) for k in ("g", "x0", "v0"))
    t = req.sample_times()[:, None]
    exact_x = x0 + v0 * t + 0.5 * g * t * t
    exact_v = v0 + g * t
    scale = float(np.abs(exact_x).max() + np.abs(exact_v).max())
    tol = theory.roundoff(req.steps, scale)
    err = np.asarray(res.trajectory["position"]) - exact_x
    assert np.abs(err - (-0.5 * g * t * dt)).max() <= tol
    assert err[-1, 1] > 0  # above the parabola: the opposite of the slides' scheme
    assert np.abs(np.asarray(res.trajectory["velocity"]) - exact_v).max() <= tol
    assert res.values["final_position"][2] == 0.0


def test_free_fall_error_halves_with_dt():
    """The error is exactly ½|g|·T·dt (above), so e(dt)/e(dt/2) = 2 up to rounding δ on each:
    |ratio − 2| ≤ (δ_c + 2δ_f)/(e_f − δ_f)."""
    errs, tols = [], []
    for dt in (2e-3, 1e-3):
        rec = run_case("free_fall", "pymunk", dt=dt, trajectories=False)
        errs.append(rec["metrics"]["position_error_final"])
        tols.append(theory.roundoff(rec["steps"], 10.0))
    assert abs(errs[0] / errs[1] - 2) <= (tols[0] + 2 * tols[1]) / (errs[1] - tols[1])


@pytest.mark.parametrize("scenario", ["free_fall", "projectile"])
def test_free_fall_records_pass(scenario):
    """The record's bound is on |error| = ½|g|·t·dt, which pymunk meets with the opposite sign."""
    rec = run_case(scenario, "pymunk", trajectories=False)
    assert rec["status"] == "ok" and rec["passed"], rec["checks"]


# -- the bouncing ball ------------------------------------------------------------------------


@pytest.mark.parametrize("dt", [1e-3, 5e-4])
def test_bounce_apexes_follow_e(dt):
    """Apex n against e^(2n)·h₀ within 2n·v₁·dt (models.bouncing_ball.bounce_truth: the impact found up to one
    step late, ≤ v₁·dt in position, and the rebound speed off by ≤ g·dt, ≤ v₁·dt in apex, per bounce),
    checked apex by apex; impact times within the record's bound.  Elasticities 0.9 × 1.0 = e."""
    rec = run_case("bouncing_ball", "pymunk", dt=dt, trajectories=False)
    assert rec["status"] == "ok" and rec["passed"], rec["checks"]
    p = catalog.get("bouncing_ball").request(dt=dt).params
    v1 = np.sqrt(2 * 9.8 * p["x0"][1])
    got, want = np.asarray(rec["values"]["apex_heights"]), np.asarray(rec["truth"]["apex_heights"])
    assert len(got) == p["n_apex"] == len(want)
    n = np.arange(1, len(want) + 1)
    assert np.all(np.abs(got - want) <= 2 * n * v1 * dt)


# -- inertia: pymunk's moment functions ---------------------------------------------------------


@pytest.mark.parametrize(
    "scenario", ["inertia_disc", "inertia_ring", "inertia_rectangle", "inertia_rod", "inertia_box"]
)
def test_moment_functions_are_exact(scenario):
    """moment_for_circle/box/segment are the closed forms of thin uniform shapes; evaluated in double
    precision they meet the record's 1e-12 relative bound (a few ulps).  For the box and the rod each
    I_aa is the engine's moment of the projection onto the plane ⟂ a (uniform rectangles, a segment,
    a point), which is exact since I_aa = ∫(r² − r_a²) dm depends only on that projection."""
    rec = run_case(scenario, "pymunk")
    assert rec["status"] == "ok" and rec["passed"], rec["checks"]
    assert rec["notes"] and "moment_for" in rec["notes"][0]
    if scenario in ("inertia_disc", "inertia_ring", "inertia_rectangle"):
        # a lamina: pymunk has only I_zz; the in-plane moments are its segments' (the rectangle) or
        # I_zz/2 by the perpendicular-axis theorem (the round ones), said so in the note
        ixx, iyy, izz = rec["values"]["inertia_diagonal"]
        assert ixx > 0 and iyy > 0 and ixx + iyy == pytest.approx(izz, rel=1e-15)
        assert ("moment_for_segment" if scenario == "inertia_rectangle" else "perpendicular-axis") in rec["notes"][0]


# -- the 2D rigid body ---------------------------------------------------------------------------


@pytest.mark.parametrize("scenario", ["hovercraft_straight", "hovercraft_turn", "constant_torque_spin"])
def test_rigid_body_error_is_explicit_eulers_leading_term(scenario):
    """pymunk's error over the run is dt·e₁(t) of *explicit* Euler (variational equation,
    comparisons.theory, local error (−½a, −½ȧ)) up to the O(dt²) remainder ρ·dt·max|e₁|, ρ from
    the theory's allowance at dt·‖J‖ (‖J‖∞ ≤ 2.5 s⁻¹), plus rounding.  The same error is *not* the
    semi-implicit scheme's dt·e₁ wherever the two differ: the signature names the integrator."""
    req, res = _run(scenario)
    dt = req.dt
    rho = _remainder_allowance(dt, RIGID2D_J)
    explicit = rigid2d_leading_error(req, "explicit_euler")
    semi = rigid2d_leading_error(req, "semi_implicit_euler")
    for key, (err, cols) in rigid2d_errors(req, res).items():
        scale = float(np.abs(np.asarray(res.trajectory[key])).max())
        lead = explicit[:, cols]
        bound = rho * dt * np.linalg.norm(lead, axis=1).max() + theory.roundoff(req.steps, scale)
        assert np.linalg.norm(err - dt * lead, axis=1).max() <= bound, key
        gap = dt * np.linalg.norm(semi[:, cols] - lead, axis=1).max()
        if (
            gap > 4 * bound
        ):  # the schemes differ here by more than both allowances: the semi-implicit term misses
            assert np.linalg.norm(err - dt * semi[:, cols], axis=1).max() > bound, key


def test_rigid_body_is_explicit_euler_to_rounding():
    """An independent explicit-Euler loop of the slides' hovercraft, x' = x + v dt, Ω' = Ω + ω dt,
    v' = v + (R(Ω)Σf − k v)/m dt, ω' = ω + (Στ − k ω)/I dt, with the forces of the state before the
    step: pymunk must equal it to rounding (4ε per operation per step, comparisons.theory.roundoff)."""
    req, res = _run("hovercraft_turn")
    p, dt = req.params, req.dt
    x, v = np.array(p["x0"], float), np.array(p["v0"], float)
    ang, w = float(p["angle0"]), float(p["omega0"])
    for k in range(req.steps):
        on = thrusters_on_at(p["schedule"], k * dt)
        f_local = sum((np.asarray(f) for n, _, f in thrusters_from(p["thrusters"]) if n in on), np.zeros(2))
        tau = sum(r[0] * f[1] - r[1] * f[0] for n, r, f in thrusters_from(p["thrusters"]) if n in on)
        tau += p["applied_torque"]
        force = rotation(ang) @ f_local - p["kd"] * v
        x, ang = x + v * dt, ang + w * dt
        v, w = v + force / p["mass"] * dt, w + (tau - p["kd"] * w) / p["inertia"] * dt
    tol = theory.roundoff(req.steps, float(np.abs(x).max() + np.abs(v).max() + abs(ang)))
    assert np.abs(np.asarray(res.values["final_position"][:2]) - x).max() <= tol
    assert np.abs(np.asarray(res.values["final_velocity"][:2]) - v).max() <= tol
    assert (
        abs(res.values["final_angle"] - ang) <= tol and abs(res.values["final_angular_velocity"] - w) <= tol
    )


@pytest.mark.parametrize("scenario", ["hovercraft_straight", "constant_torque_spin"])
def test_rigid_body_records_pass(scenario):
    """Straight run and constant torque: explicit Euler's first-order error is inside the records'
    semi-implicit bounds (dt·|e₁| ×1.25): on v and ω the two schemes are the same update, and on x and Ω
    the explicit scheme's e₁ is no larger here."""
    rec = run_case(scenario, "pymunk", trajectories=False)
    assert rec["status"] == "ok" and rec["passed"], [c for c in rec["checks"] if not c["passed"]]


@pytest.mark.xfail(
    strict=True,
    reason=(
        "pymunk is explicit Euler, not the slides' semi-implicit Euler: on hovercraft_turn (dt = 1e-3) its"
        " position error peaks at 4.01e-3 m against the record's semi-implicit bound 3.83e-3 m"
        " (dt·max|e₁| ×1.25); the error is explicit Euler's own leading term to 0.05 %"
        " (test_rigid_body_error_is_explicit_eulers_leading_term)"
    ),
)
def test_hovercraft_turn_record_passes():
    rec = run_case("hovercraft_turn", "pymunk", trajectories=False)
    assert rec["status"] == "ok" and rec["passed"], [c for c in rec["checks"] if not c["passed"]]


def test_first_order_convergence_on_the_turn():
    """e(dt) = dt·e₁(1 + ρ(dt)) with |ρ| ≤ 25·dt·‖J‖ (the theory's allowance, above), so the halving
    ratio e(dt)/e(dt/2) lies in 2(1 − ρ)/(1 + ρ) … 2(1 + ρ)/(1 − ρ) with ρ at the larger dt."""
    errs = {
        dt: run_case("hovercraft_turn", "pymunk", dt=dt, trajectories=False)["metrics"][
            "position_error_final"
        ]
        for dt in (2e-3, 1e-3)
    }
    rho = _remainder_allowance(2e-3, RIGID2D_J)
    ratio = errs[2e-3] / errs[1e-3]
    assert 2 * (1 - rho) / (1 + rho) <= ratio <= 2 * (1 + rho) / (1 - rho), ratio
