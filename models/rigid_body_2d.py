"""The 2D rigid body and the hovercraft (slides §1.5, §1.6, ``CHovercraft::simulate``).

State y = (x, y, Ω, vx, vy, ω).  Each step the thrusters that are on push with their body-frame forces
fᵢ at body-frame points rᵢ:  F = Σ R(Ω)fᵢ − k·v,  τ = Σ (rᵢ × fᵢ)_z + τ₀ − k·ω,  then semi-implicit Euler.
The thrusters (name, r, f) are scene data in the scenario file; a schedule switches them on for
start ≤ t < end.

Truths: a closed form where nothing turns the body while it is pushed (every thruster set constant over
the run, and either no thrust or no torque from any source with ω₀ = 0; any initial angle); elsewhere
the ODE solved by DOP853 at rtol 1e-12 between thruster switches.
"""

from __future__ import annotations

import math

import numpy as np

from comparisons import theory
from comparisons.criteria import criterion, traj_array
from pbm import mutation
from pbm.model import (
    DocExample,
    Metric,
    ModelSpec,
    ParamSpec,
    Plot,
    Scheme,
    Shape,
    Signature,
    TruthCheck,
)
from pbm.protocol import Request

from .common import (
    RUN_SITES,
    SAMPLE_TIMES,
    SAMPLES_JUDGED_ONE_BY_ONE,
    final_error,
    nonnegative,
    positive,
    series_err,
    series_error,
    vec_err,
)

from .rigid_body_2d_truths import (  # noqa: F401 - the truths and the scene data, importable from the model
    _table,
    _y0,
    closed_form_truth,
    closed_form_why_not,
    late_switch_error,
    ode_truth,
    on_at,
    rhs_at,
    rigid2d_closed,
    rigid2d_ode,
    rigid2d_rhs,
    second_order_error,
    segment_thrusters,
    segments,
    switch_step,
    thrusters,
    truth_cost,
)

VEC3 = (3,)



# -- grading: the integrator's signature, and the hovercraft with one thing wrong -------------------------

def scheme_predictions(request: Request) -> dict[str, dict[str, np.ndarray]]:
    """scheme → {series key → dt·e₁ at the sample times} (comparisons.theory.leading_errors), each with the
    error every step-based scheme makes alike where a thruster switch falls between steps
    (:func:`late_switch_error`, as the truth's tolerance has it)."""
    p, t, dt = request.params, request.sample_times(), request.dt
    cuts = sorted({c for seg in p["schedule"] for c in (seg["start"], seg["end"]) if 0 < c < t[-1]})
    out = {}
    zeros = np.zeros((len(t), 1))
    late = late_switch_error(request)
    for scheme, e in theory.leading_errors(rhs_at(p), _y0(p), t, n_pos=3, breakpoints=cuts).items():
        e = (e + late) * dt
        out[scheme] = {"position": np.hstack([e[:, :2], zeros]), "velocity": np.hstack([e[:, 3:5], zeros]),
                       "angle": e[:, 2], "angular_velocity": e[:, 5]}
    return out


# -- grading: the mistake operators' sites of CHovercraft::simulate (pbm.mutation) --------------------------

SITES = (
    mutation.term("hover.drag_v", "the drag on v", "F −= k_d·v"),
    mutation.term("hover.drag_w", "the drag on ω", "τ −= k_d·ω"),
    mutation.term("hover.drag", "the drag (on v and on ω)", "F −= k_d·v and τ −= k_d·ω", ops=("sign", "dropped")),
    mutation.choice("hover.drag_law", "the drag law", "linear drag: F −= k_d·v and τ −= k_d·ω",
                    ("quadratic_v", "with a quadratic drag −k_d·|v|·v on v in place of the linear −k_d·v"),
                    ("quadratic", "with quadratic drags −k_d·|v|·v and −k_d·|ω|·ω in place of the linear ones")),
    mutation.choice("hover.rotate", "the thrusters' forces", "F = Σ R(Ω)·f, R(Ω) = [[cos Ω, −sin Ω], [sin Ω, cos Ω]]",
                    ("local", "with the thrusters' forces left in the body frame (not turned by R(Ω))"),
                    ("inverse", "with the thrusters' forces turned the other way, by R(−Ω)"),
                    ("degrees", "with the angle Ω converted as if it were in degrees (cos(Ω·π/180)): Ω is in"
                                " radians")),
    mutation.coupled("hover.rotation", "the rotation R(Ω)·f", "(f_x, f_y) ← (cos Ω·f_x − sin Ω·f_y,"
                     " sin Ω·f_x + cos Ω·f_y), both from the f before the turn", first="f_x", rest="f_y",
                     components=("x", "y")),
    mutation.order("hover.torque", "the cross product r × f", "τ = Σ (r × f)_z = Σ (r_x·f_y − r_y·f_x)"),
    mutation.choice("hover.torque_term", "the cross product r × f", "(r × f)_z = r_x·f_y − r_y·f_x",
                    ("sign", "with r_x·f_y + r_y·f_x (the sign of the second term reversed)")),
    mutation.choice("hover.torque_sign", "the thrusters' torques", "τ = Σ (r × f)_z, each with its sign (a thruster"
                    " on the left turns the craft the other way)", ("magnitude", ("with each torque taken as |r × f|"
                                                                                 " (its sign lost)"))),
    mutation.choice("hover.torque_frame", "the torque's frame", "τ = Σ (r × f)_z with r and f both in the body frame",
                    ("world", ("with each torque taken from the force already turned into the world frame"
                              " (r × R(Ω)·f)"))),
    mutation.term("hover.applied", "the applied torque", "τ = applied_torque + Σ (r × f)_z", ops=("sign", "dropped")),
    mutation.choice("hover.schedule", "the schedule's bounds", "a segment fires while start ≤ t < end",
                    ("end_included", "with a segment also firing at its end (start ≤ t ≤ end)"),
                    ("start_excluded", "with a segment firing for start < t ≤ end"),
                    ("no_end", "with every thruster left on after its segment's end")),
    mutation.index("hover.switch_time", "the time the thrusters are switched at", "at step k the thrusters on at"
                   " t = k·dt (the time before the step) fire"),
    mutation.choice("hover.update", "the update order", "v ← v + (dt/m)·F, x ← x + dt·v, ω ← ω + (dt/I)·τ,"
                    " Ω ← Ω + dt·ω, each position with the new velocity",
                    ("explicit", "with x and Ω moved by the velocities from before the step (explicit Euler)"),
                    ("explicit_x", "with x moved by the velocity from before the step"),
                    ("explicit_angle", "with Ω moved by the angular velocity from before the step"),
                    ("trapezoid", "with x and Ω moved by the mean of the velocities before and after the step"),
                    ("trapezoid_x", "with x moved by the mean of the velocities before and after the step"),
                    ("trapezoid_angle", ("with Ω moved by the mean of the angular velocities before and after the"
                                        " step")),
                    ("taylor", "with an extra ½·(F/m)·dt² in the position update (x ← x + v·dt + ½·a·dt²)"),
                    ("stale_v", "with v never updated (x moved by v₀ all along)"),
                    ("stale_omega", "with ω never updated (Ω turned by ω₀ all along)")),
    mutation.choice("hover.inertia", "the moment of inertia", "ω ← ω + (dt/I)·τ",
                    ("mass", "with the mass m in place of the moment of inertia I"),
                    ("dropped", "without dividing by I (ω ← ω + τ·dt)")),
    mutation.choice("hover.mass", "the mass", "v ← v + (dt/m)·F", ("dropped", "without dividing by m (v ← v + F·dt)")),
    *RUN_SITES,
)


def _wrapped(_params: dict, values: dict, trajectory: dict | None) -> tuple[dict, dict | None]:
    """The angle reported in (−π, π] (a program that wraps Ω)."""
    wrap = lambda a: float(math.remainder(a, 2 * math.pi))
    v = {**values, "final_angle": wrap(values["final_angle"])}
    t = None if trajectory is None else {**trajectory, "angle": [wrap(a) for a in trajectory["angle"]]}
    return v, t


MORE = (mutation.Operator("angle_wrapped", "rigid_body_2d", "your angles are the right ones kept in (−π, π]: the"
                          " protocol asks Ω itself, which turns past ±π (Ω ← Ω + dt·ω, unwrapped)",
                          "your angles are the right ones kept in (−π, π]: the protocol asks Ω itself, unwrapped",
                          answer=_wrapped, family="convention"),)

#: the constants a hovercraft program might hard-code, and the course's own values
CONSTANTS = {"kd": ("k_d", "N·s/m"), "mass": ("m", "kg"), "inertia": ("I", "kg·m²"), "x0": ("x₀", "m"),
             "v0": ("v₀", "m/s"), "angle0": ("Ω₀", "rad"), "omega0": ("ω₀", "rad/s")}
WRITTEN = (
    mutation.Written("kd", 0.3, "k_d = 0.3 N·s/m", "the course's C++ code"),
    mutation.Written("kd", 0.5, "k_d = 0.5 N·s/m", "the slides"),
    mutation.Written("mass", 1.0, "m = 1 kg", "the slides"),
    mutation.Written("inertia", 1.0, "I = 1 kg·m²", "the slides"),
    mutation.Written("inertia", lambda p: 1.0 / p["kd"] if p["kd"] else p["inertia"], "I = 1/k_d"),
    mutation.Written("x0", [0.0, 0.0], "x₀ = 0"), mutation.Written("v0", [0.0, 0.0], "v₀ = 0"),
    mutation.Written("angle0", 0.0, "Ω₀ = 0"), mutation.Written("omega0", 0.0, "ω₀ = 0"),
)


# -- hard case: stiff drag ---------------------------------------------------------------------------------

def stiff_drag(hc, request, rec, traj):
    """finite; |v| ≤ 2|F|/kd at every step (semi-implicit Euler: iff dt ≤ 2m/kd)."""
    p = request.params
    table = _table(p)
    on = {e for seg in p["schedule"] for e in segment_thrusters(seg)}
    F = np.array([table[e][1] for e in on]).reshape(-1, 2).sum(axis=0)
    v_term = float(np.linalg.norm(F)) / float(p["kd"])
    v = traj_array(traj, "velocity")
    m = {"kd_dt_over_m": float(p["kd"]) * request.dt / float(p["mass"]), "terminal_speed": v_term}
    if v is None:
        return [criterion("trajectory", math.nan, math.nan, False, "the engine returned no velocity trajectory")], m
    vmax = float(np.max(np.linalg.norm(v, axis=1)))
    m["speed_max"] = vmax
    m["final_speed_rel_error"] = abs(float(np.linalg.norm(v[-1])) - v_term) / v_term
    return [criterion("bounded", vmax, 2 * v_term, vmax <= 2 * v_term,
                      "|v| ≤ 2·|F|/kd at every step (m/s); the exact speed rises monotonically to |F|/kd")], m


class RigidBody2D(ModelSpec):
    name = "rigid_body_2d"
    title = "The 2D rigid body and the hovercraft (§1.6)"
    lecture = "1.5–1.6"
    order = 11
    time_stepped = True
    params = {
        "mass": positive("kg", "mass"),
        "inertia": positive("kg*m^2", "moment of inertia about z"),
        "kd": nonnegative("N*s/m", "linear drag coefficient on v (and N·m·s on ω)"),
        "x0": ParamSpec("m", "initial position"),
        "v0": ParamSpec("m/s", "initial velocity"),
        "angle0": ParamSpec("rad", "initial angle Ω"),
        "omega0": ParamSpec("rad/s", "initial angular velocity ω"),
        "applied_torque": ParamSpec("N*m", "constant extra torque"),
        "thrusters": ParamSpec("", "the thrusters: name, position r (m) and force f (N) in the body frame"),
        "schedule": ParamSpec("", "thruster schedule: segments {start, end (s), thrusters}, on for start ≤ t < end"),
    }
    values = {"final_position": Shape(VEC3, "m", "(x, y, 0) after the last step"),
              "final_velocity": Shape(VEC3, "m/s", "(vx, vy, 0) after the last step"),
              "final_angle": Shape((), "rad", "angle Ω after the last step"),
              "final_angular_velocity": Shape((), "rad/s", "angular velocity ω after the last step")}
    trajectory = {"t": Shape(("k",), "s", "sample times"),
                  "position": Shape(("k", 3), "m", "(x, y, 0) at each sample"),
                  "velocity": Shape(("k", 3), "m/s", "(vx, vy, 0) at each sample"),
                  "angle": Shape(("k",), "rad", "Ω at each sample"),
                  "angular_velocity": Shape(("k",), "rad/s", "ω at each sample")}
    truths = {"rigid2d_closed_form": closed_form_truth, "rigid2d_ode": ode_truth}
    truth_checks = {name: TruthCheck(
        "tests/test_truths_everywhere.py::test_rigid_body_truths_against_an_independent_integration",
        "a Radau or LSODA solution of the rigid-body ODE at rtol 1e-10, over draws of every documented parameter")
        for name in truths}
    general_truth = "rigid2d_ode"
    metrics = (
        final_error("position", "m", "x"),
        final_error("velocity", "m/s", "v"),
        series_error("position", "m", "x"),
        series_error("velocity", "m/s", "v", informational=SAMPLES_JUDGED_ONE_BY_ONE),
        Metric("angle_error_final", "rad", "|Ω − Ω_true| at the final time",
               lambda i: vec_err([i.values.get("final_angle", math.nan)], [i.truth.values["final_angle"]]),
               value_keys=("final_angle",)),
        Metric("angular_velocity_error_final", "rad/s", "|ω − ω_true| at the final time",
               lambda i: vec_err([i.values.get("final_angular_velocity", math.nan)],
                                 [i.truth.values["final_angular_velocity"]]),
               value_keys=("final_angular_velocity",), series="angular_velocity"),
        Metric("angle_error_max", "rad", "max over the samples of |Ω − Ω_true|",
               lambda i: series_err(i.trajectory, i.truth.series, "angle"), series="angle",
               informational=SAMPLES_JUDGED_ONE_BY_ONE),
    )
    primary = ("position_error_max", 1e-3)
    plot = Plot("position", "path", path=True, feedback=("angle", "position"))
    schemes = (Scheme("semi_implicit_euler", "the slides' semi-implicit Euler (CHovercraft::simulate, §1.6)"),)
    fidelity = (("final_position", "final_velocity", "final_angle", "final_angular_velocity"),
                ("position", "velocity", "angle", "angular_velocity"))
    course_floats = {"kd": "the course's CHovercraft declares k_d (float k_d)"}
    signature = Signature(("position", "velocity", "angle", "angular_velocity"), scheme_predictions)
    # -- mistake operators (pbm.mutation) --
    sites = SITES
    more_operators = MORE
    constants = CONSTANTS
    exchangeable = (("mass", "inertia"),)
    constants_written = WRITTEN
    informational = SAMPLE_TIMES
    hard_cases = {"stiff_drag": stiff_drag}
    example = DocExample("hovercraft_turn", 1e-3, 3e-3)
    doc = """\
### `rigid_body_2d` — the 2D rigid body and the hovercraft (§1.5, §1.6)

params: `mass` (kg), `inertia` (kg·m²), `kd` (drag, N·s/m on v and N·m·s on ω), `x0`, `v0` (2-vectors),
`angle0` (Ω, rad), `omega0` (ω, rad/s), `applied_torque` (a constant torque, N·m), `thrusters` (a list of
`{"name": …, "position": [x, y], "force": [x, y]}` in the hovercraft's local frame) and `schedule` (a list
of segments `{"start": s, "end": s, "thrusters": [names]}`; each segment also lists the same names under
`"engines"`, the key of earlier versions of this protocol).

The thrusters of every catalog scenario are the slides' (`Hovercraft.cpp`), in this order:

| thruster | r (where the force acts, m) | f (the force, N) |
|---|---|---|
| `LEFT_THRUST` | (−1, −1) | (0, 1) |
| `RIGHT_THRUST` | (1, −1) | (0, 1) |
| `RIGHT_SIDE` | (1, 1) | (−1, 0) |
| `FRONT_BRAKE` | (0, 1.5) | (0, −1) |
| `LEFT_SIDE` | (−1, 1) | (1, 0) |

At step k (k = 0 … steps − 1, time `t = k·dt`) a thruster is on if some segment has
`start ≤ t < end` and lists it. Then, exactly as `CHovercraft::simulate`:

1. `F = Σ R(Ω)·f` over the thrusters that are on, with `R(Ω) = [[cos Ω, −sin Ω], [sin Ω, cos Ω]]`;
2. `τ = applied_torque + Σ (r × f)_z = applied_torque + Σ (r_x f_y − r_y f_x)` (in the local frame);
3. drag: `F ← F − kd·v`, `τ ← τ − kd·ω`;
4. `v ← v + (dt/m)·F`, `x ← x + dt·v`, `ω ← ω + (dt/I)·τ`, `Ω ← Ω + dt·ω`.

values: `final_position`, `final_velocity` (as 3-vectors (x, y, 0)), `final_angle`,
`final_angular_velocity` · trajectory: `t`, `position`, `velocity` (k × 3, z = 0), `angle`,
`angular_velocity` (k numbers).
"""

    def derive(self, params: dict) -> dict:
        """Each schedule segment lists its thrusters under both ``thrusters`` and ``engines`` (pbm/1)."""
        out = dict(params)
        out["schedule"] = [{**seg, "thrusters": segment_thrusters(seg), "engines": segment_thrusters(seg)}
                           for seg in params["schedule"]]
        return out

    def validate(self, params: dict) -> None:
        names = [t.get("name") for t in params["thrusters"]]
        for t in params["thrusters"]:
            if not isinstance(t.get("name"), str) or len(t.get("position", [])) != 2 or len(t.get("force", [])) != 2:
                raise ValueError("each thruster needs a name, a 2-vector position (m) and a 2-vector force (N),"
                                 f" got {t!r}")
        for seg in params["schedule"]:
            if not {"start", "end"} <= set(seg):
                raise ValueError(f"each schedule segment needs start and end (s), got {seg!r}")
            for name in segment_thrusters(seg):
                if name not in names:
                    raise ValueError(f"unknown hovercraft thruster {name!r} (thrusters: {', '.join(names)})")

    def truth_cost(self, truth: str, request: Request) -> tuple[float, str]:
        """The ODE and error equations' time, from how far the body turns while pushed (:func:`truth_cost`)."""
        return truth_cost(request.params, request.duration)

    def why_not(self, truth: str, request: Request) -> str | None:
        if truth == "rigid2d_closed_form":
            return closed_form_why_not(request.params, request.duration)
        return None


SPEC = RigidBody2D()
