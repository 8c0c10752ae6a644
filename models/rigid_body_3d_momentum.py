"""The world-frame angular momentum of the torque-free box: how far the lecture's scheme lets it drift.

H = R·I·ω is constant for the exact motion.  The slides' step — ω ← ω + dt·I⁻¹(−ω × Iω), then
R ← R·exp([ω·dt]×) with the new ω — has, to first order in dt, ω_k = ω(t_k) + dt·e(t_k) and
R_k = R(t_k)·exp([dt·ψ(t_k)]×) with ψ the orientation's error in the body frame:

    e' = J(ω)·e − ½ω̈                        (explicit Euler on Euler's equations: local error −½dt²ω̈)
    ψ' = −ω × ψ + e + ½ω̇,   e(0) = ψ(0) = 0

(one step: exp(−[Ω]×)·exp([dt·ψ]×)·exp([dt·ω_new]×) with the exact increment Ω = dt·ω + ½dt²ω̇ + O(dt³) and
ω_new = ω + dt·ω̇ + dt·e leaves exp([dt·(ψ − dt·ω × ψ + dt·(e + ½ω̇))]×)).  So the answer's H is off by
R·dt·(ψ × Iω + I·e) + O(dt²), and its relative drift max_t |H(t) − H(0)|/|H(0)| is at most
1.25·dt·max_t |ψ × Iω + I·e| / |H| (×1.25 for the O(dt²) remainder, as everywhere) plus the rounding of R
over the run.  ω(t) is the truth's own motion (Jacobi-elliptic or the ODE); (e, ψ) are integrated by DOP853
along it, once per parameters (they do not depend on dt), in the units of the spin and over one period where ω
repeats (:func:`models.rigid_body_3d_truths.linear_along`).
"""

from __future__ import annotations

import math

import numpy as np

from comparisons import theory
from pbm.model import Tolerance
from pbm.protocol import Request

from .common import params_key
from .rigid_body_3d_truths import _scales, largest_omega, linear_along


def _derivatives(I: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ω̇, J(ω), ω̈) of ω̇ = I⁻¹(−ω × Iω) (rad/s², 1/s, rad/s³)."""
    I1, I2, I3 = I
    w1, w2, w3 = w
    wd = np.array([(I2 - I3) * w2 * w3 / I1, (I3 - I1) * w3 * w1 / I2, (I1 - I2) * w1 * w2 / I3])
    J = np.array([[0.0, (I2 - I3) * w3 / I1, (I2 - I3) * w2 / I1],
                  [(I3 - I1) * w3 / I2, 0.0, (I3 - I1) * w1 / I2],
                  [(I1 - I2) * w2 / I3, (I1 - I2) * w1 / I3, 0.0]])
    return wd, J, J @ wd


def momentum_error(request: Request, motion, until_s: float = math.inf) -> np.ndarray:
    """|ψ × Iω + I·e| at the request's sample times up to ``until_s`` (kg·m²/s per unit dt) along the exact
    ``motion`` (the truth's: ``omega(t)`` (k × 3) and ``omega_at(t)``).  (e, ψ) are carried in the units of the spin
    (:func:`models.rigid_body_3d_truths.linear_along`: e = S²·ẽ, ψ = S·ψ̃, so the sum is S²·|ψ̃ × Iu + I·ẽ|) and,
    where ω repeats within the run, over one period of it."""
    p = request.params
    I = np.asarray(p["inertia_diagonal"], dtype=float)
    t = request.sample_times()
    t = t[t <= until_s]
    S = _scales(motion, I)[0]

    def A(u):
        wd, J, _ = _derivatives(I, u)
        cross = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
        return np.block([[J, np.zeros((3, 3))], [np.eye(3), -cross]])

    def b(u):
        wd, _, wdd = _derivatives(I, u)
        return np.concatenate([-0.5 * wdd, 0.5 * wd])

    key = ("momentum", params_key({"inertia_diagonal": p["inertia_diagonal"], "omega0": p["omega0"]}))
    z = linear_along(motion, I, t, key, A, b, 6)
    u = motion.omega(t) / S
    return S * S * np.linalg.norm(np.cross(z[:, 3:], I * u) + I * z[:, :3], axis=1)


#: the turn by the new ω may be made exactly (θ = |ω|·dt) or by a consistent step whose angle is θ − c·θ³ + …:
#: c = 1/12 for a normalised first-order quaternion step (2·atan(θ/2)), 1/3 for the polar factor of
#: R·(1 + [ω·dt]×) (atan θ); the protocol allows any of them
TURN_FORM_C = 1.0 / 3.0


def turn_form_angle(request: Request, steps) -> np.ndarray:
    """How far the form of the turn can rotate the orientation after ``steps`` steps, rad: each step's rotation
    about ω is off by at most c·θ³ (:data:`TURN_FORM_C`), θ = |ω|·dt ≤ ω_max·dt, and those rotation errors add
    at most (R_k = R_{k−1}·E_k: the angle between two orientations is a bi-invariant distance, so conjugation by
    the later turns keeps each error's size), so steps·c·(ω_max·dt)³ with ω_max the largest |ω| of the exact
    motion (:func:`models.rigid_body_3d_truths.largest_omega`; ×1.25: the scheme's own drift off the invariants and what is left of the
    series)."""
    I = np.asarray(request.params["inertia_diagonal"], dtype=float)
    w_max = largest_omega(I, np.asarray(request.params["omega0"], dtype=float))
    return theory.REMAINDER_ALLOWANCE * np.asarray(steps, dtype=float) * TURN_FORM_C * (w_max * request.dt) ** 3


def turn_form_latitude(request: Request, steps) -> np.ndarray:
    """The fidelity allowance of a quaternion output after ``steps`` steps (``pbm.model.Latitude``): two unit
    quaternions whose rotations are φ apart differ by at most 2·sin(φ/4) ≤ φ/2 in each component."""
    return 0.5 * turn_form_angle(request, steps)


def turn_form_drift(request: Request, omega) -> float:
    """How far the form of the turn can move H = R·I·ω over the run, kg·m²/s: a step's turn off by δ ≤ c·θ³
    about ω turns every later world H by δ about the world's image of ω̂, moving it by δ·|ω̂ × Iω|, so at most
    c·dt³·Σ_k |ω_k|²·|ω_k × Iω_k| along the exact motion (the sum over the samples, each interval at its larger
    end; ×1.25 as everywhere).  Small near a principal axis, where Iω ∥ ω."""
    I = np.asarray(request.params["inertia_diagonal"], dtype=float)
    w = omega(request.sample_times())
    f = np.sum(w * w, axis=1) * np.linalg.norm(np.cross(w, I * w), axis=1)
    per = np.maximum(f[:-1], f[1:]) @ np.diff(np.asarray(request.sample_steps(), dtype=float)) if len(f) > 1 else (
        float(f[0]) * request.steps)
    return theory.REMAINDER_ALLOWANCE * TURN_FORM_C * request.dt ** 3 * float(per)


def momentum_drift_tolerance(request: Request, motion, until_s: float = math.inf) -> Tolerance:
    """The bound on ``angular_momentum_drift`` (module docstring), relative to |H|, over the samples up to
    ``until_s`` (the truth's judged time: beyond it the first-order theory does not hold)."""
    I = np.asarray(request.params["inertia_diagonal"], dtype=float)
    H = float(np.linalg.norm(I * np.asarray(request.params["omega0"], dtype=float)))
    lead = float(np.max(momentum_error(request, motion, until_s))) * request.dt / H
    turn = turn_form_drift(request, motion.omega) / H
    return Tolerance(theory.REMAINDER_ALLOWANCE * lead + turn + theory.roundoff(request.steps, 1.0),
                     (f"up to {until_s:.6g} s: " if math.isfinite(until_s) else "")
                     + f"the slides' step turns the orientation by the new ω: H = R·I·ω drifts by dt·|ψ × Iω + I·e| ="
                     f" {lead:.3g} of |H| at most (e the error of ω, ψ the orientation's, from their variational"
                     f" equations along the exact motion) ×{theory.REMAINDER_ALLOWANCE}, plus {turn:.2g} for the form"
                     " of the turn (exact or a consistent first-order step: θ − c·θ³ per step, c ≤ 1/3) and rounding")
