"""Torque-free rotation of a 3D rigid body (slides §1.5: H = Iω, Στ = Iα, Euler's equations).

Body frame with principal axes I = diag(I₁, I₂, I₃): Iω̇ = −ω × Iω.  Truth: the Jacobi-elliptic
solution (:mod:`comparisons.elliptic`) where it applies and is accurate (three distinct moments, not a
steady spin, away from the separatrix and a symmetric body: :func:`elliptic_why_not`), else the ODE by DOP853 at
rtol 1e-12 (:class:`OdeMotion`); kinetic energy and the world angular momentum are constant.
The body is the scenario's uniform box; its inertia is derived once by the harness.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from comparisons import elliptic, theory
from comparisons.criteria import criterion, num, traj_array
from pbm import mutation
from pbm.model import (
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

VEC3 = (3,)


def euler_rhs(inertia: Any):
    """Torque-free Euler equations ω̇ = I⁻¹(−ω × Iω) in the body frame (rad/s²)."""
    I = np.asarray(inertia, dtype=float)

    def f(_t, w):
        return np.array([(I[1] - I[2]) * w[1] * w[2] / I[0], (I[2] - I[0]) * w[2] * w[0] / I[1],
                         (I[0] - I[1]) * w[0] * w[1] / I[2]])

    return f


#: the elliptic solution is used where its inputs lose at most this much to cancellation (relative)
ELLIPTIC_CANCELLATION = 1e-8


def elliptic_why_not(inertia: Any, omega0: Any) -> str | None:
    """None where :func:`comparisons.elliptic.solve` is accurate for (I, ω₀), else why not.

    It needs three distinct moments.  It forms H² − 2T·Iᵢ term by term (:func:`comparisons.elliptic.excess`):
    for the largest and smallest moments every term has one sign, so the amplitudes and λ are accurate even
    near a steady spin about those axes; the middle axis's mixes signs, and its relative accuracy
    ε·Σ|terms|/|H² − 2T·I_b| is how well the side of the separatrix and 1 − m are known (m near 1 also
    loses ε/(1 − m) to its own rounding).  The moment gaps are known to ε·I_max/gap (a near-symmetric
    body).  Where the largest of these losses exceeds :data:`ELLIPTIC_CANCELLATION` the ODE is the truth.
    """
    I, w = np.asarray(inertia, dtype=float), np.asarray(omega0, dtype=float)
    if len(set(I.tolist())) != 3:
        return "two principal moments are equal (a symmetric body precesses: no Jacobi-elliptic solution)"
    lo, mid, hi = (int(i) for i in np.argsort(I))
    d = {i: elliptic.excess(I, w, i) for i in (lo, hi)}  # H² − 2T·Iᵢ, each of one sign
    if 0 in d.values():
        return "a steady spin about a principal axis (the elliptic amplitudes are 0)"
    terms = I * w * w * (I - I[mid])
    d_mid = abs(float(np.sum(terms)))
    gaps = [abs(I[i] - I[j]) for i in range(3) for j in range(i)]
    eps = np.finfo(float).eps
    side = eps * float(np.sum(np.abs(terms))) / d_mid if d_mid > 0 else math.inf
    near_one = 0.0
    if math.isfinite(side):
        a, c = (lo, hi) if float(np.sum(terms)) > 0 else (hi, lo)
        # 1 − m = (I_c − I_a)(H² − 2T·I_b) / ((I_c − I_b)(H² − 2T·I_a)) (Landau & Lifshitz §37's m)
        one_minus_m = abs((I[c] - I[a]) * d_mid / ((I[c] - I[mid]) * d[a]))
        near_one = eps / one_minus_m if one_minus_m > 0 else math.inf
    loss = max(side, near_one, eps * float(I.max()) / min(gaps))
    if loss > ELLIPTIC_CANCELLATION:
        return (f"its inputs cancel to {loss:.2g} relative (ω₀ near the separatrix, a spin about the middle axis,"
                " or a near-symmetric body)")
    return None


class OdeMotion:
    """Torque-free ω(t) by DOP853 at rtol 1e-12, with the interface of the elliptic solution: ``omega(t)``,
    ``energy``, ``momentum``, ``flip_times(T)`` (the strict sign changes of the middle component, located
    on the dense solution by brentq).

    Euler's equations are homogeneous quadratic, ω̇ = Q(ω), so ω(t) = s·u(s·t) with s = |ω₀| and u the
    solution from the unit vector ω₀/s: the solver works on numbers of order one (atol 1e-15) whatever
    the spin (a tiny ω₀ otherwise makes every error estimate 0/0)."""

    def __init__(self, inertia: Any, omega0: Any, t_end: float) -> None:
        from scipy.integrate import solve_ivp
        from scipy.optimize import brentq

        I, w0 = np.asarray(inertia, dtype=float), np.asarray(omega0, dtype=float)
        self._s = float(np.linalg.norm(w0))
        sol = solve_ivp(euler_rhs(I), (0.0, self._s * t_end), w0 / self._s, method="DOP853", rtol=1e-12,
                        atol=1e-15, dense_output=True)
        if not sol.success:
            raise ValueError(f"the torque-free ODE failed: {sol.message}")
        self._sol = sol.sol
        self.energy = 0.5 * float(np.sum(I * w0**2))
        self.momentum = float(np.linalg.norm(I * w0))
        mid = int(np.argsort(I)[1])
        grid = np.unique(np.concatenate([sol.t, 0.5 * (sol.t[1:] + sol.t[:-1])]))
        ub = self._sol(grid)[mid]
        self._flips = np.array([brentq(lambda x: self._sol(x)[mid], grid[i], grid[i + 1], xtol=1e-15)
                                for i in np.nonzero(ub[:-1] * ub[1:] < 0)[0]]) / self._s

    def omega(self, t_s: Any) -> np.ndarray:
        return self._s * self._sol(self._s * np.atleast_1d(np.asarray(t_s, dtype=float))).T

    def flip_times(self, t_end: float) -> np.ndarray:
        return self._flips[(self._flips > 0) & (self._flips <= t_end)]


def _motion(req: Request, general: bool):
    I, w0 = req.params["inertia_diagonal"], req.params["omega0"]
    return OdeMotion(I, w0, req.duration) if general else elliptic.solve(I, w0)


def torque_free(req: Request, general: bool = False) -> Truth:
    """ω(t) from the Jacobi-elliptic solution (``general``: the ODE, :class:`OdeMotion`); kinetic energy and
    world angular momentum are constant."""
    p = req.params
    I = np.asarray(p["inertia_diagonal"], dtype=float)
    sol = _motion(req, general)
    t = req.sample_times()
    w = sol.omega(t)
    e1 = theory.leading_error(euler_rhs(I), np.asarray(p["omega0"], float), t, n_pos=0, velocity_only=True,
                              cache_key=("torque_free", params_key(p)))
    scale = float(np.abs(w).max())
    # δT = Σ Iᵢωᵢδωᵢ ≤ |Iω|·|δω| and |Iω| = |H| is constant: relative drift ≤ 2|H|·|δω|/(2T).
    e1n = np.linalg.norm(e1, axis=1)
    omega_tol = first_order_tolerance(float(e1n.max()), req.dt, req.steps, scale, "ω over the run")
    drift_bound = 2 * sol.momentum * float(e1n.max()) * req.dt / (2 * sol.energy)
    return Truth(
        values={"final_angular_velocity": w[-1].tolist(), "kinetic_energy_drift": 0.0, "angular_momentum_drift": 0.0,
                "flip_times": sol.flip_times(req.duration).tolist()},
        series={"omega_body": w},
        sample_bounds={"omega_body": first_order_sample_bounds(e1n, req.dt, req.steps, scale)},
        tolerances={
            "omega_error_max": omega_tol,
            # the bound takes δω at its largest and along Iω; near a steady spin the drift is of second order
            # in the wobble, and the slides' scheme uses a fiftieth of it (torque_free_stable): a reach of 0.01
            "kinetic_energy_drift": Tolerance.of_rounding(
                theory.roundoff(req.steps, 1.0), 1.0,
                "relative energy drift ≤ 2|H|·|δω|/(2T), with |δω| the leading ω error of a first-order method",
                method=theory.REMAINDER_ALLOWANCE * drift_bound, reach=0.01),
        },
        notes=["the torque-free ODE by DOP853 at rtol 1e-12 (checked against an independent integration in"
               " tests/test_truths_everywhere.py)" if general else
               f"Jacobi elliptic solution, m = {sol.m:.6g}, period {sol.period():.6g} s"])


def torque_free_ode(req: Request) -> Truth:
    """The general truth: :func:`torque_free` with ω(t) from the ODE, where the elliptic solution does not
    apply (:func:`elliptic_why_not`)."""
    return torque_free(req, general=True)


def torque_free_flips(req: Request, general: bool = False) -> Truth:
    """The torque-free truth plus a flip-time tolerance from the same e₁(t) (δω ≈ dt·e₁).

    At a true flip t_f the middle component crosses zero with slope s_f = ω̇_mid(t_f); an error δω_mid
    shifts the crossing by |δω_mid| / |s_f| ≤ dt |e₁(t_f)| / |s_f|.  The crossings are found by linear
    interpolation between samples h apart, which errs by ≤ h² max|ω̈_mid| / (8 |s_f|).  The factor 1.25
    is :data:`comparisons.theory.REMAINDER_ALLOWANCE` for the O(dt²) remainder.
    """
    tr = torque_free(req, general)
    p = req.params
    I = np.asarray(p["inertia_diagonal"], dtype=float)
    sol = _motion(req, general)
    f = euler_rhs(I)
    flips = sol.flip_times(req.duration)
    if len(flips):
        mid = int(np.argsort(I)[1])
        e1_f = np.linalg.norm(theory.leading_error(f, np.asarray(p["omega0"], float), np.concatenate([[0.0], flips]),
                                                   n_pos=0, velocity_only=True,
                                                   cache_key=("torque_free", params_key(p)))[1:], axis=1)
        w_f = sol.omega(flips)
        slope = np.abs(np.array([f(0.0, wi)[mid] for wi in w_f]))
        # max |ω̈_mid| over the run from second differences of the exact solution on a fine grid
        h = req.dt * req.sample_stride
        fine = np.linspace(0.0, req.duration, max(2001, int(req.duration / 1e-3)))
        w_fine = sol.omega(fine)[:, mid]
        wpp_max = float(np.max(np.abs(np.diff(w_fine, 2)))) / (fine[1] - fine[0]) ** 2
        bound = float(np.max(theory.REMAINDER_ALLOWANCE * req.dt * e1_f / slope + h * h * wpp_max / (8 * slope)))
        # δω_mid is bounded by |e₁| of all three components: the slides' scheme moves a crossing by about
        # half of it (hard_intermediate_axis: 0.4), a reach of 0.2
        tr.tolerances["flip_time_error_max"] = Tolerance(
            bound, "a crossing moves by |δω_mid|/|ω̇_mid| ≤ dt|e₁(t_f)|/|ω̇_mid(t_f)| (×1.25), plus h²·max|ω̈|/(8|ω̇|)"
                   " for locating it between samples h apart (models.rigid_body_3d)", reach=0.2)
    tr.notes.append("torque_free_flips: the torque-free truth with a flip-time tolerance")
    return tr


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


def _flip_error(i) -> float:
    flips, true_flips = i.values.get("flip_times", []), i.truth.values["flip_times"]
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
    sol = elliptic.solve(I, omega0)
    t = np.linspace(0.0, duration, max(2001, int(duration / 5e-3)))
    f = euler_rhs(I)
    wd = np.array([f(0.0, w) for w in sol.omega(t)])
    g = np.sum(I * wd * wd, axis=1)
    integral = float(np.sum(0.5 * (g[1:] + g[:-1]) * np.diff(t)))
    return dt * integral / (2 * sol.energy)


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
    got = list(rec.get("values", {}).get("flip_times", []))
    if "truth" in rec:
        want = list(rec["truth"].get("flip_times", []))
    else:  # a probe without the truth: the exact flips from the Jacobi-elliptic solution (cheap)
        want = elliptic.solve(request.params["inertia_diagonal"], request.params["omega0"]).flip_times(
            request.duration).tolist()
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
        Metric("omega_error_max", "rad/s", "max over the samples of |ω_body − ω_true|",
               lambda i: series_err(i.trajectory, i.truth.series, "omega_body"), series="omega_body"),
        Metric("kinetic_energy_drift", "1", "max over the run of |T(t) − T(0)| / T(0)",
               lambda i: float(i.values.get("kinetic_energy_drift", NAN))),
        Metric("angular_momentum_drift", "1", "max over the run of |H(t) − H(0)| / |H(0)| (world frame)",
               lambda i: float(i.values.get("angular_momentum_drift", NAN))),
        Metric("flip_time_error_max", "s", "max |t_flip − t_flip,true| over the flips both show", _flip_error,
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
        motion = _motion(request, self.why_not("torque_free", request) is not None)
        tr.tolerances["angular_momentum_drift"] = momentum_drift_tolerance(request, motion.omega)
        return tr

    def derived_values(self, request: Request, result: Result) -> dict[str, Any]:
        traj = result.trajectory
        if traj and "omega_body" in traj:
            return rotation_invariants(traj, arr(request.params["inertia_diagonal"]))
        return {}


SPEC = RigidBody3D()
