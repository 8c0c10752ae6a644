"""Torque-free rotation of a 3D rigid body (slides §1.5: H = Iω, Στ = Iα, Euler's equations).

Body frame with principal axes I = diag(I₁, I₂, I₃): Iω̇ = −ω × Iω.  Truth: the Jacobi-elliptic
solution (:mod:`comparisons.elliptic`, accurate up to the separatrix) where there is one (three distinct
moments, not a steady spin: :func:`elliptic_why_not`), else the ODE by DOP853 at rtol 1e-12
(:class:`OdeMotion`); kinetic energy and the world angular momentum are constant.  Near the middle axis the
lecture scheme's motion is judged as far as its first-order error theory reaches (:mod:`models.rigid_body_3d_truths`).
The body is the scenario's uniform box; its inertia is derived once by the harness.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from comparisons import elliptic, theory
from comparisons.criteria import criterion, num, traj_array
from pbm import mutation
from pbm.model import (
    JUDGED_UNTIL,
    DocExample,
    Latitude,
    Metric,
    ModelSpec,
    ParamSpec,
    Plot,
    Scheme,
    Shape,
    Tolerance,
    Truth,
    TruthCheck,
)
from pbm.protocol import Request, Result

from .common import (
    NAN,
    RUN_SITES,
    SAMPLE_TIMES,
    arr,
    first_order_sample_bounds,
    first_order_tolerance,
    params_key,
    positive,
    series_err,
    vec_err,
)
from .rigid_body_3d_momentum import momentum_drift_tolerance, turn_form_latitude
from .rigid_body_3d_truths import (  # noqa: F401 - the truths, importable from the model's module
    OdeMotion,
    elliptic_why_not,
    euler_rhs,
    first_order_energy_gain,
    judged_until,
    motion,
    torque_free,
    torque_free_flips,
    torque_free_ode,
    truth_cost,
    window,
)

VEC3 = (3,)


# -- quantities from an implementation's own trajectory --------------------------------------------------

def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(w, x, y, z) unit quaternions (k, 4) to rotation matrices (k, 3, 3)."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], axis=1)


def rotation_invariants(traj: dict, inertia: np.ndarray) -> dict[str, Any]:
    """Energy and world angular-momentum drift, and flip times, from a 3D trajectory."""
    w = arr(traj["omega_body"])
    energy = 0.5 * np.sum(inertia * w**2, axis=1)
    out: dict[str, Any] = {"kinetic_energy_drift": float(np.max(np.abs(energy - energy[0])) / energy[0])}
    if "quaternion" in traj:
        H = np.einsum("kij,kj->ki", quat_to_matrix(arr(traj["quaternion"])), inertia * w)
        out["angular_momentum_drift"] = float(np.max(np.linalg.norm(H - H[0], axis=1)) / np.linalg.norm(H[0]))
    mid = int(np.argsort(inertia)[1])
    t = arr(traj["t"])
    # a flip is a strict sign change of the middle component (a signed zero is no sign): between the
    # nonzero samples around it, by linear interpolation
    wb = w[:, mid]
    nz = np.nonzero(wb)[0]
    out["flip_times"] = [float(t[i] - wb[i] * (t[j] - t[i]) / (wb[j] - wb[i]))
                         for i, j in itertools.pairwise(nz) if wb[i] * wb[j] < 0]
    return out


def _judged_flips(flips: Any, truth_values: dict) -> list:
    """The flips up to the truth's judged time (:func:`models.rigid_body_3d_truths.judged_until`)."""
    t_star = window(truth_values)
    return [x for x in flips if x <= t_star]


def _omega_error_max(i) -> float:
    """max |ω − ω_true| over the samples up to the truth's judged time (all of them where it judges the run)."""
    t_star = window(i.truth.values)
    if not math.isfinite(t_star):
        return series_err(i.trajectory, i.truth.series, "omega_body")
    keep = i.request.sample_times() <= t_star
    traj = i.trajectory
    if not traj or "omega_body" not in traj or len(traj["omega_body"]) != len(keep):
        return NAN
    return series_err({"omega_body": arr(traj["omega_body"])[keep]}, {"omega_body": i.truth.series["omega_body"][keep]},
                      "omega_body")


def _drift_in_window(key: str, series: tuple[str, ...]) -> Callable:
    """The metric ``key`` (a drift of :func:`rotation_invariants`) over the samples up to the truth's judged
    time, from the answer's own ``series``; the answer's own value where the whole run is judged."""

    def metric(i) -> float:
        t_star = window(i.truth.values)
        if not math.isfinite(t_star):
            return float(i.values.get(key, NAN))
        keep = i.request.sample_times() <= t_star
        traj = i.trajectory
        if not traj or any(k not in traj or len(traj[k]) != len(keep) for k in series):
            return NAN
        sub = {k: arr(traj[k])[keep] for k in ("t", *series)}
        return rotation_invariants(sub, np.asarray(i.request.params["inertia_diagonal"], dtype=float))[key]

    return metric


def _flip_error(i) -> float:
    flips, true_flips = _judged_flips(i.values.get("flip_times", []), i.truth.values), i.truth.values["flip_times"]
    true_flips = _judged_flips(true_flips, i.truth.values)
    n = min(len(flips), len(true_flips))
    if n and len(flips) == len(true_flips):
        return float(np.max(np.abs(arr(flips[:n]) - arr(true_flips[:n]))))
    return 0.0 if not true_flips else NAN


# -- hard cases -----------------------------------------------------------------------------------------

def bounded_rotation(hc, request, rec, traj):
    """finite; kinetic energy and world |H| within ±band of their start (no blow-up)."""
    band = float(hc.get("band", 0.5))
    vals = rec.get("values", {})
    out, m = [], {}
    for key, what in (("kinetic_energy_drift", "kinetic energy"), ("angular_momentum_drift", "world |H|")):
        v = num(vals.get(key))
        if math.isfinite(v):
            m[key] = v
            out.append(criterion(key, v, band, v <= band, f"{what} stays within ±{band:.0%} of its start"))
    w = traj_array(traj, "omega_body")
    if w is not None:
        m["omega_max"] = float(np.max(np.linalg.norm(w, axis=1)))
    return out, m


def lecture_energy_drift(inertia: Any, omega0: Any, duration: float, dt: float) -> float:
    """Leading-order relative energy gain of explicit Euler on Euler's equations, (dt/2T)∫ω̇ᵀIω̇ dt.

    ω ← ω + dt·f(ω) with ωᵀI f = 0 gains exactly ½dt²·fᵀI f per step, so the energy grows by
    (dt/2)∫ω̇ᵀIω̇ dt + O(dt²) (evaluated along the exact Jacobi-elliptic motion).
    """
    I = np.asarray(inertia, dtype=float)
    return float(first_order_energy_gain(elliptic.solve(I, omega0), I, np.array([duration]), dt)[-1])


def conservation(hc, request, rec, traj):
    """finite; the listed drift metrics ≤ band (1 %); the lecture scheme's leading-order energy gain
    (dt/2T)∫ω̇ᵀIω̇ is reported beside it."""
    band = float(hc.get("band", 0.01))
    out, m = [], {}
    for key in hc.get("metrics", []):
        v = num(rec.get("metrics", {}).get(key))
        m[key] = v
        out.append(criterion(key, v, band, v <= band,
                             f"conserved to {band:.0%} over the run (relative, max over samples)"))
    w = traj_array(traj, "omega_body")
    if w is not None and "inertia_diagonal" in request.params:
        I = np.asarray(request.params["inertia_diagonal"], dtype=float)
        energy = 0.5 * np.sum(I * w**2, axis=1)
        m["kinetic_energy_change_final"] = float(energy[-1] / energy[0] - 1)  # sign: gain > 0, loss < 0
        m["lecture_scheme_energy_drift_first_order"] = lecture_energy_drift(I, request.params["omega0"],
                                                                            request.duration, request.dt)
    return out, m


def flip_times(hc, request, rec, traj):
    """finite; as many flips as the exact motion, each within flip_fraction of the time between flips."""
    frac = float(hc.get("flip_fraction", 0.05))
    if "truth" in rec:
        judged = rec["truth"]
        want = list(rec["truth"].get("flip_times", []))
    else:  # a probe without the truth: the exact flips from the Jacobi-elliptic solution (cheap)
        I = np.asarray(request.params["inertia_diagonal"], dtype=float)
        sol = elliptic.solve(I, request.params["omega0"])
        want = sol.flip_times(request.duration).tolist()
        judged = {JUDGED_UNTIL: judged_until(sol, I, request.dt, request.duration)[0]}
    # as many as the exact motion up to where the lecture scheme's motion is predicted (the truth's window)
    got, want = _judged_flips(rec.get("values", {}).get("flip_times", []), judged), _judged_flips(want, judged)
    m = {"flips": float(len(got)), "flips_exact": float(len(want))}
    out = [criterion("flip_count", float(len(got)), float(len(want)), len(got) == len(want),
                     "as many middle-axis sign changes as the exact motion")]
    if len(want) >= 2 and len(got) == len(want):
        gap = float(np.min(np.diff(want)))
        err = float(np.max(np.abs(np.asarray(got) - np.asarray(want))))
        m["flip_time_error_max"] = err
        out.append(criterion("flip_timing", err, frac * gap, err <= frac * gap,
                             f"every flip within {frac:.0%} of the {gap:.3g} s between flips of its exact time (s)"))
    check = next((c for c in rec.get("checks", []) if c["metric"] == "flip_time_error_max"), None)
    if check is not None:
        m["flip_time_bound"] = num(check["bound"])
    return out, m


# -- grading: the mistake operators (pbm.mutation) ------------------------------------------------------------

SITES = (
    mutation.order("euler.gyro", "the cross product ω × I·ω", "I·α = τ − ω × I·ω (Euler's equations)"),
    mutation.coupled("euler.gyro_product", "the cross product ω × I·ω", "ω × I·ω = (ω₂·I₃ω₃ − ω₃·I₂ω₂,"
                     " ω₃·I₁ω₁ − ω₁·I₃ω₃, ω₁·I₂ω₂ − ω₂·I₁ω₁), every component from the ω given", first="ω₁",
                     rest="ω₂ and ω₃", components=("first", "second", "third")),
    mutation.term("euler.gyro_term", "the gyroscopic term ω × I·ω", "I·α = τ − ω × I·ω",
                  ops=("dropped", "doubled", "halved")),
    mutation.choice("euler.inverse", "I⁻¹", "α = I⁻¹·(τ − ω × I·ω): each component divided by its moment Iᵢ",
                    ("dropped", "without dividing by the moments (α = τ − ω × I·ω)"),
                    ("times", "with the torque multiplied by the moments instead of divided (α = I·(τ − ω × I·ω))"),
                    *((order, "with α₁, α₂, α₃ divided by " + ", ".join(f"I{'₁₂₃'[int(i)]}" for i in order)
                       + " (the moments mixed up)") for order in ("021", "102", "120", "201", "210"))),
    mutation.choice("euler.update", "the update of ω", "ω ← ω + dt·α with α from the ω before the step, all three"
                    " components together", ("in_place", ("with ω₁, ω₂, ω₃ updated one after another in place, each"
                                             " from the components already updated"))),
    mutation.order("orient.product", "the orientation product", "q ← q ⊗ Δq (R ← R·exp([ω·dt]×)): ω is in the"
                   " body frame, so Δq multiplies on the right"),
    mutation.coupled("orient.matrix", "the product R·exp([ω·dt]×)", "R ← R·E: each entry Σₖ R_ik·E_kj from the R"
                     " before the step", first="R_i1", rest="R_i2 and R_i3"),
    mutation.choice("orient.form", "the turn of each step", "q ← q ⊗ Δq with Δq = (cos(θ/2), sin(θ/2)·ω/|ω|): a"
                    " unit quaternion", ("unnormalised", ("with the first-order step q ← q + ½·q ⊗ (0, ω)·dt never"
                                                          " normalised (|q| grows each step: divide q by |q|)"))),
    mutation.choice("orient.velocity", "the ω that turns the orientation", "turn the orientation by the new ω,"
                    " after its update", ("old", "with the orientation turned by the ω from before the step")),
    mutation.term("orient.angle", "the rotation angle |ω|·dt of each step",
                  "Δq = (cos(θ/2), sin(θ/2)·ω/|ω|) with θ = |ω|·dt", ops=("doubled", "halved")),
    *RUN_SITES,
)


def _box_swapped(i: int, j: int):
    """The box's moments m(b² + c²)/12, … computed with edges i and j exchanged (a derived input)."""
    def change(params: dict) -> dict | None:
        size = list(params["size"])
        if size[i] == size[j]:
            return None
        size[i], size[j] = size[j], size[i]
        a, b, c = size
        m = params["mass"]
        return {**params, "inertia_diagonal": [m * (b * b + c * c) / 12, m * (a * a + c * c) / 12,
                                               m * (a * a + b * b) / 12]}
    return change


def _quaternion_as(convert):
    """Every reported quaternion (w, x, y, z) turned into another convention by ``convert``."""
    def answer(_params: dict, values: dict, trajectory: dict | None) -> tuple[dict, dict | None]:
        v = {**values, "final_quaternion": convert(values["final_quaternion"])}
        t = None if trajectory is None else {**trajectory, "quaternion": [convert(q) for q in trajectory["quaternion"]]}
        return v, t
    return answer


def _operators() -> tuple[mutation.Operator, ...]:
    axes = "xyz"
    out = []
    for i, j in ((0, 1), (0, 2), (1, 2)):
        text = (f"your answers match Euler's equations with the box's moments computed with its {axes[i]} and"
                f" {axes[j]} edges exchanged: I_xx = m(b² + c²)/12, I_yy = m(a² + c²)/12, I_zz = m(a² + b²)/12 for"
                " edges a, b, c along x, y, z (or use the request's inertia_diagonal)")
        out.append(mutation.Operator(f"box.edges_{axes[i]}{axes[j]}", "rigid_body_3d", text, text,
                                     params=_box_swapped(i, j), family="derived"))
    for key, convert, words in (
            ("xyzw", lambda q: [q[1], q[2], q[3], q[0]], "in the order (x, y, z, w)"),
            ("conjugate", lambda q: [q[0], -q[1], -q[2], -q[3]], "conjugated (the world → body rotation)")):
        text = (f"your orientations are the right ones {words}: the protocol asks the body → world rotation as"
                " (w, x, y, z)")
        out.append(mutation.Operator(f"quaternion.{key}", "rigid_body_3d", text, text,
                                     answer=_quaternion_as(convert), family="convention"))
    return tuple(out)


class RigidBody3D(ModelSpec):
    name = "rigid_body_3d"
    title = "Torque-free rotation in 3D (§1.5)"
    lecture = "1.5"
    order = 10
    time_stepped = True
    cost_weight = 3.0  # Python-side cost per step of the 3D models
    params = {
        "mass": positive("kg", "mass of the box"),
        "size": positive("m", "edge lengths along the body x, y, z axes"),
        "omega0": ParamSpec("rad/s", "initial angular velocity in the body frame"),
        "inertia_diagonal": ParamSpec("kg*m^2", "principal moments of the box, computed by the harness",
                                      required=False, hidden=True),
    }
    values = {"final_angular_velocity": Shape(VEC3, "rad/s", "ω in the body frame after the last step"),
              "final_quaternion": Shape((4,), "1", "orientation (w, x, y, z), unit length", kind="quaternion")}
    trajectory = {"t": Shape(("k",), "s", "sample times"),
                  "omega_body": Shape(("k", 3), "rad/s", "ω (body frame) at each sample"),
                  "quaternion": Shape(("k", 4), "1", "orientation (w, x, y, z) at each sample", kind="quaternion")}
    truths = {"torque_free": torque_free, "torque_free_flips": torque_free_flips, "torque_free_ode": torque_free_ode}
    truth_checks = {
        "torque_free": TruthCheck(
            "tests/test_truths.py::test_elliptic_solution_matches_a_tight_ode_solve_and_conserves",
            "a DOP853 solution of Euler's equations at rtol 1e-12"),
        "torque_free_flips": TruthCheck(
            "tests/test_truths_independent.py::test_flip_times_against_a_tight_ode_solution",
            "the sign changes of the middle axis's ω in a DOP853 solution at rtol 1e-12"),
        "torque_free_ode": TruthCheck(
            "tests/test_truths_everywhere.py::test_rigid_body_truths_against_an_independent_integration",
            "a Radau or LSODA solution at rtol 1e-10, over draws of every documented parameter"),
    }
    general_truth = "torque_free_ode"
    metrics = (
        Metric("omega_error_final", "rad/s", "|ω_body − ω_true| at the final time",
               lambda i: vec_err(i.values.get("final_angular_velocity"), i.truth.values["final_angular_velocity"]),
               value_keys=("final_angular_velocity",),
               informational="ω at the final time, shown for reading: omega_error_max bounds every sample, the"
                             " last one included"),
        Metric("omega_error_max", "rad/s", "max over the samples of |ω_body − ω_true| (up to the truth's"
               " judged_until where it has one)", _omega_error_max, series="omega_body"),
        Metric("kinetic_energy_drift", "1", "max over the run of |T(t) − T(0)| / T(0) (up to the truth's"
               " judged_until where it has one)", _drift_in_window("kinetic_energy_drift", ("omega_body",))),
        Metric("angular_momentum_drift", "1", "max over the run of |H(t) − H(0)| / |H(0)| (world frame; up to the"
               " truth's judged_until where it has one)",
               _drift_in_window("angular_momentum_drift", ("omega_body", "quaternion"))),
        Metric("flip_time_error_max", "s", "max |t_flip − t_flip,true| over the flips both show (up to the"
               " truth's judged_until where it has one)", _flip_error,
               informational="bounded by the torque_free_flips truth, on a body that flips; the other truths"
                             " have no flips to time"),
    )
    primary = ("omega_error_max", 1e-3)
    plot = Plot("omega_body", "ω_y in the body frame (rad/s)", index=1, feedback=("omega_body",),
                all_components=True)
    schemes = (Scheme("semi_implicit_euler", "the slides' Euler step on Euler's equations (§1.5)"),)
    # the orientation as a rotation (q and −q agree): the slides' turn by the new ω, in any consistent form
    fidelity = (("final_angular_velocity", "final_quaternion"), ("omega_body", "quaternion"))
    latitude = {key: Latitude("the turn by the new ω may be exact or a consistent first-order step (a normalised"
                              " q + ½·dt·q ⊗ (0, ω), the polar factor of R·(1 + [ω·dt]×)): θ − c·θ³ per step,"
                              " c ≤ 1/3", turn_form_latitude) for key in ("final_quaternion", "quaternion")}
    # -- mistake operators (pbm.mutation) --
    sites = SITES
    more_operators = _operators()
    informational = SAMPLE_TIMES
    hard_cases = {"bounded_rotation": bounded_rotation, "conservation": conservation, "flip_times": flip_times}
    example = DocExample("torque_free_stable", 1e-3, 2e-3)
    doc = """\
### `rigid_body_3d` — torque-free rotation (§1.5)

params: `inertia_diagonal` (principal moments I₁, I₂, I₃, kg·m², computed by the harness from the box),
`omega0` (body frame, rad/s), and `mass`, `size` (the box they come from).

Each step: `ω ← ω + dt·I⁻¹(−ω × Iω)` (Euler's equations without torque, body frame), then turn the
orientation by the **new** ω over dt: by the rotation of angle `θ = |ω|·dt` about ω, e.g. the quaternion
`q ← q ⊗ (cos(θ/2), sin(θ/2)·ω/|ω|)`, renormalised (start from the identity; ω is in the body frame, so the
step multiplies on the right). ω and the orientation are compared with the lecture's scheme; the
orientation as a rotation (q and −q are the same). The form of the turn is yours: an exact one (a matrix
exponential, Rodrigues' formula) is the lecture's to round-off, and a consistent first-order step (a normalised
`q + ½·dt·q ⊗ (0, ω)`, or `R·(1 + [ω·dt]×)` re-orthonormalised by its polar factor) is accepted to within what
it can differ, `c·(|ω|·dt)³` per step with `c ≤ 1/3`. The world angular momentum R·I·ω and the kinetic energy
are checked too.

values: `final_angular_velocity` (body frame), `final_quaternion` ((w, x, y, z), w ≥ 0) ·
trajectory: `t`, `omega_body` (k × 3), `quaternion` (k × 4).
"""

    def derive(self, params: dict) -> dict:
        """The box's principal moments m(b²+c², a²+c², a²+b²)/12, kg·m²."""
        out = dict(params)
        if "inertia_diagonal" not in out:
            a, b, c = out["size"]
            m = out["mass"]
            out["inertia_diagonal"] = [m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12]
        return out

    def validate(self, params: dict) -> None:
        """ω₀ is a 3-vector with kinetic energy a normal double: the drifts are relative to it."""
        for key in ("size", "omega0"):
            if len(params[key]) != 3:
                raise ValueError(f"{key} must be a 3-vector, got {len(params[key])} components")
        I = np.asarray(self.derive(params)["inertia_diagonal"], dtype=float)
        energy = 0.5 * float(np.sum(I * np.asarray(params["omega0"], dtype=float) ** 2))
        if not energy >= np.finfo(float).tiny:
            raise ValueError(f"omega0 must set the box spinning: its kinetic energy ½Σ Iᵢωᵢ² = {energy:.3g} J is"
                             " not a normal number, and the energy and momentum drifts are relative to it")

    def why_not(self, truth: str, request: Request) -> str | None:
        if truth in ("torque_free", "torque_free_flips"):
            return elliptic_why_not(request.params["inertia_diagonal"], request.params["omega0"])
        return None

    def truth_cost(self, truth: str, request: Request) -> tuple[float, str]:
        """The variational equations' time (:func:`models.rigid_body_3d_truths.truth_cost`)."""
        general = truth == self.general_truth or self.why_not(truth, request) is not None
        return truth_cost(request, general)

    def truth_used(self, name: str, request: Request) -> str:
        if name == "torque_free_flips" and self.why_not(name, request) is not None:
            return f"torque_free_flips on the motion of {self.general_truth}"
        return super().truth_used(name, request)

    def truth(self, name: str, request: Request) -> Truth:
        """As :meth:`ModelSpec.truth`; where the elliptic solution does not apply, ``torque_free_flips`` keeps
        its flip-time tolerance, computed on the ODE's motion.  Every torque-free truth bounds the world
        angular momentum's drift (:mod:`models.rigid_body_3d_momentum`)."""
        why = self.why_not(name, request) if name == "torque_free_flips" else None
        if why is None:
            tr = super().truth(name, request)
        else:
            tr = torque_free_flips(request, general=True)
            tr.notes.insert(0, f"{name} does not apply here ({why}): the ODE's motion instead")
        exact = motion(request, self.why_not("torque_free", request) is not None)
        tr.tolerances["angular_momentum_drift"] = momentum_drift_tolerance(request, exact, window(tr.values))
        return tr

    def derived_values(self, request: Request, result: Result) -> dict[str, Any]:
        traj = result.trajectory
        if traj and "omega_body" in traj:
            return rotation_invariants(traj, arr(request.params["inertia_diagonal"]))
        return {}


SPEC = RigidBody3D()
