"""Truths for the hard cases (``scenarios/hard_*.toml``) that the lecture scenarios do not need.

``torque_free_flips`` is the torque-free truth (:func:`comparisons.truths.torque_free`) with a tolerance
on the flip times derived from the same leading-error coefficient e₁(t) (δω ≈ dt·e₁, comparisons.theory):
at a true flip t_f the middle component crosses zero with slope s_f = ω̇_mid(t_f); an error δω_mid
shifts the crossing by |δω_mid| / |s_f| ≤ dt |e₁(t_f)| / |s_f|.  The crossings are found by linear
interpolation between samples h apart, which errs by ≤ h² max|ω̈_mid| / (8 |s_f|).

The factor 1.25 is :data:`comparisons.theory.REMAINDER_ALLOWANCE` for the O(dt²) remainder.
"""

from __future__ import annotations

import numpy as np

from pbm.protocol import Request

from . import elliptic, theory
from .truths import Tolerance, Truth, _params_key, torque_free, truth


def euler_rhs(inertia: np.ndarray):
    """Torque-free Euler equations ω̇ = I⁻¹(−ω × Iω) in the body frame (rad/s²)."""
    I = np.asarray(inertia, dtype=float)

    def f(_t, w):
        return np.array([(I[1] - I[2]) * w[1] * w[2] / I[0], (I[2] - I[0]) * w[2] * w[0] / I[1],
                         (I[0] - I[1]) * w[0] * w[1] / I[2]])

    return f


@truth("torque_free_flips")
def torque_free_flips(req: Request) -> Truth:
    """The torque-free truth plus a flip-time tolerance (module docstring)."""
    tr = torque_free(req)
    p = req.params
    I = np.asarray(p["inertia_diagonal"], dtype=float)
    sol = elliptic.solve(I, p["omega0"])
    f = euler_rhs(I)
    flips = sol.flip_times(req.duration)
    if len(flips):
        mid = int(np.argsort(I)[1])
        e1_f = np.linalg.norm(theory.leading_error(f, np.asarray(p["omega0"], float), np.concatenate([[0.0], flips]),
                                                   n_pos=0, velocity_only=True,
                                                   cache_key=("torque_free", _params_key(p)))[1:], axis=1)
        w_f = sol.omega(flips)
        slope = np.abs(np.array([f(0.0, wi)[mid] for wi in w_f]))
        # max |ω̈_mid| over the run from second differences of the exact solution on a fine grid
        h = req.dt * req.sample_stride
        fine = np.linspace(0.0, req.duration, max(2001, int(req.duration / 1e-3)))
        w_fine = sol.omega(fine)[:, mid]
        wpp_max = float(np.max(np.abs(np.diff(w_fine, 2)))) / (fine[1] - fine[0]) ** 2
        bound = float(np.max(theory.REMAINDER_ALLOWANCE * req.dt * e1_f / slope + h * h * wpp_max / (8 * slope)))
        tr.tolerances["flip_time_error_max"] = Tolerance(
            bound, "a crossing moves by |δω_mid|/|ω̇_mid| ≤ dt|e₁(t_f)|/|ω̇_mid(t_f)| (×1.25), plus h²·max|ω̈|/(8|ω̇|)"
                   " for locating it between samples h apart (comparisons.hard_truths)")
    tr.notes.append("torque_free_flips: the torque-free truth with a flip-time tolerance")
    return tr
