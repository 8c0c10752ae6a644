"""Turn one implementation's result into errors against the truth, and check them.

:func:`evaluate` returns a JSON-ready dict with ``values`` (the implementation's, plus quantities
derived from its own trajectory such as energy drift), ``truth``, ``metrics`` (name → number, NaN when
the implementation failed to produce the quantity) and ``checks`` (metric, value, bound, passed, why).

Metric names and units:

==============================  ======  =====================================================
position_error_final / _max     m       |x − x_true| at the final time / max over the samples
velocity_error_final / _max     m/s     |v − v_true|
angle_error_final / _max        rad     |Ω − Ω_true|
angular_velocity_error_final    rad/s   |ω − ω_true|
position_error_max_particle     m       max over particles of |xᵢ − xᵢ,true| (explosion)
apex_height_error_max           m       max over apexes of |hₙ − e^(2n)h₀|
apex_height_rel_error_max       1       the same, relative to e^(2n)h₀
impact_time_error_max           s       max over impacts of |tₙ − tₙ,true|
omega_error_final / _max        rad/s   |ω_body − ω_true| (3D)
kinetic_energy_drift            1       max over the run of |T(t) − T(0)| / T(0)
angular_momentum_drift          1       max over the run of |H(t) − H(0)| / |H(0)| (world frame)
flip_time_error_max             s       max |t_flip − t_flip,true| over the flips both show
inertia_rel_error_max           1       max over axes of |I − I_true| / max(I_true)
com_error                       m       |c − c_true|
newton_error_max                SI      max abs error over f_net, a, G, τ, H components
dilation_ulps                   ulp     |Δt_e − Δt_e,true| in units in the last place of the truth
dilation_rel_error              1       |Δt_e − Δt_e,true| / Δt_e,true
dilation_excess_rel_error       1       relative error of Δt_e − Δt
stopwatch_error_max             µs      max abs error over frame dt, total elapsed and elapsed
==============================  ======  =====================================================
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pbm.protocol import Request, Result, to_jsonable

from .truths import Truth, compute

NAN = float("nan")


def _arr(x: Any) -> np.ndarray:
    return np.asarray(x, dtype=float)


def _vec_err(a: Any, b: Any) -> float:
    try:
        a, b = _arr(a), _arr(b)
        if a.shape != b.shape:
            return NAN
        return float(np.linalg.norm(a - b))
    except (TypeError, ValueError):
        return NAN


def _series_err(traj: dict | None, truth: Truth, key: str) -> float:
    """Max over samples of |traj[key] − truth.series[key]| (row norms); NaN if missing or misshapen."""
    if not traj or key not in traj or key not in truth.series:
        return NAN
    try:
        a, b = _arr(traj[key]), _arr(truth.series[key])
    except (TypeError, ValueError):
        return NAN
    if a.shape != b.shape:
        return NAN
    d = np.abs(a - b) if a.ndim == 1 else np.linalg.norm(a - b, axis=1)
    return float(np.max(d))


def _list_err(a: Any, b: Any, relative: bool = False) -> float:
    """Max abs (or relative) error of two lists, compared over the truth's length; NaN if shorter."""
    try:
        a, b = _arr(a), _arr(b)
    except (TypeError, ValueError):
        return NAN
    if a.ndim != 1 or len(a) < len(b) or len(b) == 0:
        return NAN if len(b) else 0.0
    d = np.abs(a[: len(b)] - b)
    if relative:
        d = d / np.abs(b)
    return float(d.max())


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
    w = _arr(traj["omega_body"])
    energy = 0.5 * np.sum(inertia * w**2, axis=1)
    out: dict[str, Any] = {"kinetic_energy_drift": float(np.max(np.abs(energy - energy[0])) / energy[0])}
    if "quaternion" in traj:
        H = np.einsum("kij,kj->ki", quat_to_matrix(_arr(traj["quaternion"])), inertia * w)
        out["angular_momentum_drift"] = float(np.max(np.linalg.norm(H - H[0], axis=1)) / np.linalg.norm(H[0]))
    mid = int(np.argsort(inertia)[1])
    t = _arr(traj["t"])
    wb = w[:, mid]
    idx = np.nonzero(np.signbit(wb[:-1]) != np.signbit(wb[1:]))[0]
    out["flip_times"] = [float(t[i] - wb[i] * (t[i + 1] - t[i]) / (wb[i + 1] - wb[i])) for i in idx]
    return out


def derived_values(request: Request, result: Result) -> dict[str, Any]:
    """Quantities computed from the implementation's own trajectory (not from the truth)."""
    if request.model == "rigid_body_3d" and result.trajectory and "omega_body" in result.trajectory:
        return rotation_invariants(result.trajectory, _arr(request.params["inertia_diagonal"]))
    return {}


def metrics_for(request: Request, values: dict, traj: dict | None, truth: Truth) -> dict[str, float]:
    tv, m = truth.values, request.model
    out: dict[str, float] = {}
    if m in ("particle", "rigid_body_2d", "particle_system", "bouncing_ball"):
        out["position_error_final"] = _vec_err(values.get("final_position"), tv.get("final_position"))
        out["velocity_error_final"] = _vec_err(values.get("final_velocity"), tv.get("final_velocity"))
        if "position" in truth.series:
            out["position_error_max"] = _series_err(traj, truth, "position")
            out["velocity_error_max"] = _series_err(traj, truth, "velocity")
    if m == "bouncing_ball":
        for k in ("position_error_final", "velocity_error_final"):
            out.pop(k, None)  # the final state is not compared: the truth's model differs between bounces
        out["apex_height_error_max"] = _list_err(values.get("apex_heights"), tv["apex_heights"])
        out["apex_height_rel_error_max"] = _list_err(values.get("apex_heights"), tv["apex_heights"], relative=True)
        out["impact_time_error_max"] = _list_err(values.get("impact_times"), tv["impact_times"])
    if m == "particle_system":
        try:
            d = np.linalg.norm(_arr(values["final_positions"]) - _arr(tv["final_positions"]), axis=1)
            out["position_error_max_particle"] = float(d.max())
        except (KeyError, TypeError, ValueError):
            out["position_error_max_particle"] = NAN
    if m == "rigid_body_2d":
        out["angle_error_final"] = _vec_err([values.get("final_angle", NAN)], [tv["final_angle"]])
        out["angular_velocity_error_final"] = _vec_err([values.get("final_angular_velocity", NAN)],
                                                       [tv["final_angular_velocity"]])
        out["angle_error_max"] = _series_err(traj, truth, "angle")
    if m == "rigid_body_3d":
        out["omega_error_final"] = _vec_err(values.get("final_angular_velocity"), tv["final_angular_velocity"])
        out["omega_error_max"] = _series_err(traj, truth, "omega_body")
        out["kinetic_energy_drift"] = float(values.get("kinetic_energy_drift", NAN))
        out["angular_momentum_drift"] = float(values.get("angular_momentum_drift", NAN))
        flips, true_flips = values.get("flip_times", []), tv["flip_times"]
        n = min(len(flips), len(true_flips))
        out["flip_time_error_max"] = (float(np.max(np.abs(_arr(flips[:n]) - _arr(true_flips[:n]))))
                                      if n and len(flips) == len(true_flips) else (0.0 if not true_flips else NAN))
    if m == "inertia":
        try:
            a, b = _arr(values["inertia_diagonal"]), _arr(tv["inertia_diagonal"])
            out["inertia_rel_error_max"] = float(np.max(np.abs(a - b)) / np.max(np.abs(b)))
        except (KeyError, TypeError, ValueError):
            out["inertia_rel_error_max"] = NAN
    if m == "center_of_mass":
        out["com_error"] = _vec_err(values.get("center_of_mass"), tv["center_of_mass"])
    if m == "newton":
        errs = [_list_err(values.get(k), tv[k]) for k in tv]
        out["newton_error_max"] = max(errs) if not any(math.isnan(e) for e in errs) else NAN
    if m in ("time_dilation", "light_clock"):
        got, want = float(values.get("dilated_interval", NAN)), float(tv["dilated_interval"])
        out["dilation_rel_error"] = abs(got - want) / want
        out["dilation_ulps"] = abs(got - want) / math.ulp(want)
        if "dilation_excess" in tv:
            ge, we = float(values.get("dilation_excess", NAN)), float(tv["dilation_excess"])
            out["dilation_excess_rel_error"] = abs(ge - we) / we if we else abs(ge)
    if m == "stopwatch":
        errs = [_list_err(values.get(k), tv[k]) for k in ("frame_dt_us", "total_elapsed_us")]
        errs.append(abs(float(values.get("elapsed_us", NAN)) - tv["elapsed_us"]))
        out["stopwatch_error_max"] = max(errs) if not any(math.isnan(e) for e in errs) else NAN
    return out


def evaluate(truth_name: str, request: Request, result: Result, truth: Truth | None = None) -> dict[str, Any]:
    """Values, truth, metrics and checks for one result (``truth`` may be passed in when cached)."""
    truth = truth or compute(truth_name, request)
    values = {**result.values, **derived_values(request, result)}
    metrics = metrics_for(request, values, result.trajectory, truth)
    checks = []
    for name, tol in truth.tolerances.items():
        if name not in metrics:
            continue
        v = metrics[name]
        checks.append({"metric": name, "value": v, "bound": tol.bound,
                       "passed": bool(math.isfinite(v) and v <= tol.bound), "why": tol.why})
    return {
        "values": to_jsonable(values),
        "truth": to_jsonable(truth.values),
        "metrics": to_jsonable(metrics),
        "checks": to_jsonable(checks),
        "passed": all(c["passed"] for c in checks),
        "truth_notes": truth.notes,
    }
