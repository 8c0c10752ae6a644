"""Truths whose independent check lives here (each named by its model's ``truth_checks``).

- the parabola (``particle``) against exact rational arithmetic of s₀ + v₀t + ½gt², v₀ + gt, and against a
  DOP853 solution of x'' = g;
- the explosion (``particle_system``): every particle's parabola and the cloud's mean in exact rationals;
- the intermediate-axis flip times (``rigid_body_3d``'s ``torque_free_flips``) against the sign changes of the
  middle axis's ω in a DOP853 solution of Euler's equations.

Each runs on the catalog's scenarios of the model and on random valid inputs.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from pbm import registry
from pbm import scenario as catalog
from pbm.model import EPS
from pbm.protocol import Request

SCENARIOS = catalog.catalog()
coord = st.floats(-100.0, 100.0, allow_nan=False)
vec3 = st.lists(coord, min_size=3, max_size=3)


def exact_parabola(x0, v0, g, t) -> tuple[list[list[Fraction]], list[list[Fraction]]]:
    """(s(t), v(t)) of each time in exact rationals of the doubles given."""
    F = Fraction
    xs = [[F(a) + F(b) * F(tt) + F(c) * F(tt) * F(tt) / 2 for a, b, c in zip(x0, v0, g)] for tt in t]
    vs = [[F(b) + F(c) * F(tt) for b, c in zip(v0, g)] for tt in t]
    return xs, vs


def rounding_of(x0, v0, g, t) -> float:
    """4 roundings of the largest term sum |s₀| + |v₀|t + ½|g|t² (the truth's evaluation in doubles)."""
    return 4 * EPS * float(np.max(np.abs(x0) + np.abs(v0) * np.max(t) + 0.5 * np.abs(g) * np.max(t) ** 2))


def catalog_requests(model: str) -> list[Request]:
    out = [SCENARIOS[n].request() for n in sorted(SCENARIOS) if SCENARIOS[n].model == model]
    assert out, f"the catalog has {model} scenarios"
    return out


def check_parabola(req: Request) -> None:
    p, t = req.params, req.sample_times()
    tr = registry.model("particle").truth("parabola", req)
    xs, vs = exact_parabola(p["x0"], p["v0"], p["g"], t)
    tol = rounding_of(p["x0"], p["v0"], p["g"], t)
    assert np.abs(tr.series["position"] - np.array(xs, dtype=float)).max() <= tol
    assert np.abs(tr.series["velocity"] - np.array(vs, dtype=float)).max() <= tol
    # x'' = g by DOP853: exact for a quadratic but for its own rounding (rtol 1e-13 of the state's size)
    g = np.asarray(p["g"], dtype=float)
    ode = solve_ivp(lambda _t, y, g=g: np.concatenate([y[3:], g]), (0.0, float(t[-1])),
                    np.concatenate([p["x0"], p["v0"]]), method="DOP853", rtol=1e-13, atol=1e-13, t_eval=t)
    size = 1.0 + float(np.abs(ode.y).max())
    assert np.abs(tr.series["position"] - ode.y[:3].T).max() <= 1e-10 * size


def check_explosion(req: Request) -> None:
    p, T = req.params, req.duration
    tr = registry.model("particle_system").truth("explosion", req)
    exact = [exact_parabola(p["x0"], v, p["g"], [T])[0][0] for v in p["initial_velocities"]]
    tol = rounding_of(p["x0"], np.abs(p["initial_velocities"]).max(axis=0), p["g"], [T])
    assert np.abs(np.array(tr.values["final_positions"]) - np.array(exact, dtype=float)).max() <= tol
    mean = [sum(x[i] for x in exact) / len(exact) for i in range(3)]
    # the mean of n doubles: n more roundings of the largest position (Higham's γₙ)
    assert np.abs(np.array(tr.values["final_position"]) - np.array(mean, dtype=float)).max() <= \
        tol + len(exact) * EPS * float(np.abs(np.array(exact, dtype=float)).max())


@settings(max_examples=25, deadline=None, derandomize=True, database=None)
@given(vec3, vec3, vec3, st.floats(1e-3, 10.0))
def test_parabola_against_exact_rationals_and_an_ode_solution(x0, v0, g, duration):
    """On random launches (50 steps), and on the catalog's (test_the_catalogs_kinematic_truths_too)."""
    check_parabola(Request(scenario="random", model="particle", dt=duration / 50, steps=50, sample_stride=1,
                           params={"x0": x0, "v0": v0, "g": g, "mass": 1.0}))


@settings(max_examples=10, deadline=None, derandomize=True, database=None)
@given(vec3, st.lists(vec3, min_size=1, max_size=20), vec3)
def test_explosion_against_exact_rationals(x0, velocities, g):
    """On random clouds, and on the catalog's (test_the_catalogs_kinematic_truths_too)."""
    params = {**catalog_requests("particle_system")[0].params, "x0": x0, "initial_velocities": velocities,
              "g": g, "n": len(velocities)}
    check_explosion(Request(scenario="random", model="particle_system", params=params, dt=0.02, steps=50,
                            sample_stride=1))


@pytest.mark.parametrize("model, check", [("particle", check_parabola), ("particle_system", check_explosion)])
def test_the_catalogs_kinematic_truths_too(model, check):
    for req in catalog_requests(model):
        check(req)


def flip_requests():
    out = [sc.request() for sc in SCENARIOS.values() if sc.truth == "torque_free_flips"]
    assert out, "the catalog has a flip-time scenario"
    return out


def euler_equations(I: np.ndarray):
    """ω̇ = I⁻¹(−ω × Iω), written here (rad/s²)."""
    def rhs(_t, w):
        return [(I[1] - I[2]) * w[1] * w[2] / I[0], (I[2] - I[0]) * w[2] * w[0] / I[1],
                (I[0] - I[1]) * w[0] * w[1] / I[2]]

    return rhs


def sign_changes(req: Request) -> list[float]:
    """The times ω_mid changes sign in a DOP853 solution at rtol 1e-12 (brentq on its dense output)."""
    I = np.asarray(req.params["inertia_diagonal"], dtype=float)
    mid = int(np.argsort(I)[1])
    ode = solve_ivp(euler_equations(I), (0.0, req.duration), req.params["omega0"], method="DOP853", rtol=1e-12,
                    atol=1e-12, dense_output=True)
    grid = np.linspace(0.0, req.duration, 20001)
    w = ode.sol(grid)[mid]

    def w_mid(x: float) -> float:
        return float(ode.sol(x)[mid])

    return [brentq(w_mid, grid[i], grid[i + 1], xtol=1e-14) for i in np.nonzero(w[:-1] * w[1:] < 0)[0]]


@pytest.mark.parametrize("spin", [None, [0.02, 4.0, -0.01], [-0.05, 3.0, 0.05]])
def test_flip_times_against_a_tight_ode_solution(spin):
    """Every flip of the truth is a sign change of ω_mid in DOP853 at rtol 1e-12, and no other: the crossing
    of the ODE's dense solution within 1e-7 s.  DOP853's ω is good to ~1e-9 rad/s over 30 s near the
    separatrix (tests/test_truths.py compares it with the elliptic solution to 1e-10 relative), which
    moves a crossing by δω/|ω̇_mid| ≤ 1e-9 / 0.1 s; 1e-7 s is a hundredfold above that."""
    spec = registry.model("rigid_body_3d")
    for base in flip_requests():
        req = base if spin is None else Request(**{**base.__dict__, "params": {**base.params, "omega0": spin}})
        flips = spec.truth("torque_free_flips", req).values["flip_times"]
        crossings = sign_changes(req)
        assert len(flips) == len(crossings) >= 2, (flips, crossings)
        assert np.abs(np.array(flips) - np.array(crossings)).max() <= 1e-7
