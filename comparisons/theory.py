"""What error the lecture's method must have at a given dt: the leading term of the global error.

For y' = f(y) with y = (x, v) and a = f_v(y), the slides' semi-implicit Euler
v ← v + a dt, x ← x + v_new dt has local error (method − exact) per step

    x: +½ a dt²,   v: −½ ȧ dt²

(expand x(t+h) = x + hv + ½h²a + O(h³) against x + hv + h²a, and v(t+h) = v + ha + ½h²ȧ against
v + ha).  The global error is then e(t) = dt·e₁(t) + O(dt²), where e₁ solves the variational equation

    e₁' = J(y(t)) e₁ + (½ a(t), −½ ȧ(t)),   e₁(0) = 0,

J = ∂f/∂y along the exact solution.  For free fall this gives e₁ = (½ g t, 0): the position ends
exactly ½|g|·t·dt below the parabola.  Explicit Euler (x ← x + v_old dt) has local error
(−½ a, −½ ȧ) instead; the error signature of a trajectory thus names the integrator that made it.

The helpers here integrate that equation with scipy for any smooth right-hand side, with J by
central differences, so each scenario's tolerance follows from its own dynamics.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

Rhs = Callable[[float, NDArray[np.float64]], NDArray[np.float64]]

#: local error coefficients (x, v) of the schemes we can name, per unit dt², as multiples of (a, ȧ)
SCHEMES = {
    "semi_implicit_euler": (+0.5, -0.5),  # the slides: v first, then x with the new v
    "explicit_euler": (-0.5, -0.5),  # x with the old v
    "position_first_euler": (-0.5, +0.5),  # x with the old v, then v with a at the new x
}

#: solve_ivp's explicit methods (which take no Jacobian)
EXPLICIT = ("RK23", "RK45", "DOP853")

#: factor on the leading-order error allowing for the O(dt²) remainder where dt·‖J‖ ≤ 0.01
REMAINDER_ALLOWANCE = 1.25


def jacobian(f: Rhs, t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
    """∂f/∂y at (t, y) by central differences with steps 1e-6·max(1, |yⱼ|)."""
    n = len(y)
    J = np.empty((n, n))
    for j in range(n):
        h = 1e-6 * max(1.0, abs(y[j]))
        e = np.zeros(n)
        e[j] = h
        J[:, j] = (f(t, y + e) - f(t, y - e)) / (2 * h)
    return J


_DENSE: dict[Hashable, tuple[float, list]] = {}


def leading_error(f: Rhs, y0: NDArray[np.float64], times: NDArray[np.float64], n_pos: int,
                  breakpoints: list[float] | None = None, scheme: str = "semi_implicit_euler",
                  velocity_only: bool = False, cache_key: Hashable | None = None,
                  motion: Callable[[float], NDArray[np.float64]] | None = None,
                  method: str = "DOP853", jac: Callable | None = None) -> NDArray[np.float64]:
    """e₁(t) at ``times`` (shape (k, len(y0))): the global error of ``scheme`` is dt·e₁(t) + O(dt²).

    ``y0 = (x, v)`` with the first ``n_pos`` components positions.  ``f`` must be smooth between
    ``breakpoints`` (engine switches), where the integration restarts.  With ``velocity_only`` the state
    is a velocity alone (e.g. ω of Euler's equations, updated by explicit Euler): local error −½ ȧ.
    ``motion`` (t ↦ y(t), the exact solution) is the path e₁ is carried along where the caller has it: only
    e₁ is integrated then (a path integrated alongside in double precision can leave the true one, as near a
    separatrix).  ``method`` is solve_ivp's ("LSODA" where the equations are stiff); ``jac(t, y)`` is ∂f/∂y
    where the caller has it in closed form (default: central differences, :func:`jacobian`).  e₁ does not depend on
    dt, so with a ``cache_key`` that determines ``f`` (e.g. the scenario's parameters) the dense solution is
    kept and reused for every dt of a sweep.
    """
    times = np.asarray(times, dtype=float)
    key = None if cache_key is None else (cache_key, scheme, velocity_only, n_pos, motion is not None, method,
                                          tuple(np.asarray(y0, float).tolist()), tuple(breakpoints or ()))
    cached = _DENSE.get(key) if key is not None else None
    if cached is None or cached[0] < times[-1]:
        cached = (float(times[-1]), _solve_dense(f, y0, float(times[-1]), n_pos, breakpoints, scheme, velocity_only,
                                                 motion, method, jac))
        if key is not None:
            _DENSE[key] = cached
    n = len(y0)
    out = np.empty((len(times), n))
    for a, b, sol in cached[1]:
        inside = (times >= a) & (times <= b)
        if inside.any():
            out[inside] = sol(times[inside]).T[:, -n:]
    return out


def _solve_dense(f: Rhs, y0: NDArray[np.float64], t_end: float, n_pos: int, breakpoints: list[float] | None,
                 scheme: str, velocity_only: bool, motion: Callable[[float], NDArray[np.float64]] | None = None,
                 method: str = "DOP853", jac: Callable | None = None) -> list:
    """Piecewise dense solutions [(a, b, sol)] of (y, e₁) (of e₁ alone along a given ``motion``) between the
    breakpoints."""
    cx, cv = SCHEMES[scheme]
    n = len(y0)

    def rhs(t, z):
        y, e = (motion(t), z) if motion is not None else (z[:n], z[n:])
        fy = f(t, y)
        J = jacobian(f, t, y) if jac is None else jac(t, y)
        ydot_dot = J @ fy  # d/dt f(y(t)) on a smooth piece
        src = np.empty(n)
        if velocity_only:
            src[:] = -0.5 * ydot_dot
        else:
            src[:n_pos] = cx * fy[n_pos:]  # a
            src[n_pos:] = cv * ydot_dot[n_pos:]  # ȧ
        return J @ e + src if motion is not None else np.concatenate([fy, J @ e + src])

    block_jac = None  # for an implicit method's Newton iterations: diag(J, J) (the coupling y → e₁ is one way)
    if jac is not None and method not in EXPLICIT:
        block_jac = ((lambda t, z: jac(t, motion(t))) if motion is not None
                     else (lambda t, z: np.kron(np.eye(2), jac(t, z[:n]))))
    edges = sorted({0.0, t_end, *[b for b in (breakpoints or []) if 0 < b < t_end]})
    z = np.zeros(n) if motion is not None else np.concatenate([np.asarray(y0, float), np.zeros(n)])
    # e₁ only sets a tolerance: 1e-9 relative is ample
    return solve_pieces([(a, b, rhs, block_jac) for a, b in zip(edges[:-1], edges[1:])], z, method, rtol=1e-9,
                        atol=1e-12, scaled=(slice(len(z) - n, None),) if method not in EXPLICIT else (),
                        what="the variational equation for e₁", sliver=1e-12 * t_end)


def solve_pieces(pieces: list[tuple[float, float, Rhs, Callable | None]], z0: NDArray[np.float64], method: str,
                 rtol: float, atol: float, scaled: tuple[slice, ...] = (), what: str = "the ODE",
                 sliver: float = 0.0) -> list:
    """:func:`solve_piece` over consecutive pieces (a, b, fun, jac), each starting from the last one's end:
    [(a, b, dense)].

    ``scaled`` names blocks of components (error terms) whose absolute tolerance is set relative to their own
    size instead: 1e-6 of each block's peak over the run, found by two coarse passes (to 1, then to 1e-2 of
    it).  Where a stiff solver takes a drag's r-fold and r²-fold derivatives, their rounding noise lies far
    above a fixed 1e-12 and passes for error, shrinking its steps to nothing (k/m = 1e6: 3e5 steps against
    300)."""

    def run(block_atol: list[float] | None) -> tuple[list, list[float]]:
        tol = np.full(len(z0), float(atol))
        for block, x in zip(scaled, block_atol or []):
            tol[block] = max(atol, x)
        z, out, peaks = np.asarray(z0, dtype=float), [], [0.0] * len(scaled)
        for a, b, fun, jac in pieces:
            sol, z = solve_piece(fun, a, b, z, method, rtol=rtol, atol=tol, jac=jac, what=what, sliver=sliver)
            out.append((a, b, sol))
            at_steps = sol(sol.ts)  # its steps resolve every layer
            peaks = [max(p, float(np.abs(at_steps[block]).max())) for p, block in zip(peaks, scaled)]
        return out, peaks

    if not scaled:
        return run(None)[0]
    coarse = run([1.0] * len(scaled))[1]
    finer = run([1e-2 * p for p in coarse])[1]
    return run([1e-6 * p for p in finer])[0]


def solve_piece(fun: Rhs, a: float, b: float, y0: NDArray[np.float64], method: str = "DOP853", rtol: float = 1e-9,
                atol: float | NDArray[np.float64] = 1e-12, jac: Callable | None = None, what: str = "the ODE",
                sliver: float = 0.0) -> tuple[Piece, NDArray[np.float64]]:
    """solve_ivp of y' = fun(t, y) over one smooth piece [a, b]: (the dense solution as a function of t, y(b)).

    Solved in the piece's own time τ = t − a: a stiff solver's first steps after a late start a can be
    shorter than the spacing of the floats at a, so that its times repeat (LSODA's then do) and its dense
    output is refused ("ts must be strictly increasing").  A stage at b is evaluated just before b: b's own
    right-hand side is the next piece's (a thruster switched at b), which would straddle the last step.  A
    piece no longer than ``sliver`` (two switches 1e-293 s apart) is one Euler step, its error (b − a)²·|f'|/2:
    LSODA asked to cross it crashes.
    """
    y0 = np.asarray(y0, dtype=float)
    if b - a <= sliver:
        y1 = y0 + (b - a) * np.asarray(fun(a, y0), dtype=float)
        return Piece(a, _Constant(y0, b - a)), y1
    b_in = float(np.nextafter(b, a))

    def at(tau: float) -> float:
        return min(a + tau, b_in)

    kw = {} if jac is None or method in EXPLICIT else {"jac": lambda tau, y: jac(at(tau), y)}
    sol = solve_ivp(lambda tau, y: fun(at(tau), y), (0.0, b - a), y0, method=method, rtol=rtol, atol=atol,
                    dense_output=True, **kw)
    if not sol.success:
        raise ValueError(f"{what} failed on [{a:g}, {b:g}] s ({method}): {sol.message}")
    return Piece(a, sol.sol), sol.y[:, -1]


class _Constant:
    """The dense output of a sliver: its start state throughout (OdeSolution's interface: a call, ``ts``)."""

    def __init__(self, y: NDArray[np.float64], span: float) -> None:
        self._y, self.ts = y, np.array([0.0, span])

    def __call__(self, tau: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.repeat(self._y[:, None], np.size(tau), axis=1)


class Piece:
    """A piece's dense solution as a function of t (solved in τ = t − a); ``ts`` its solver's step times."""

    def __init__(self, a: float, dense) -> None:
        self.a, self._dense, self.ts = a, dense, a + dense.ts

    def __call__(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        return self._dense(np.asarray(t, dtype=float) - self.a)


def leading_errors(f: Rhs, y0: NDArray[np.float64], times: NDArray[np.float64], n_pos: int,
                   breakpoints: list[float] | None = None) -> dict[str, NDArray[np.float64]]:
    """e₁(t) of every scheme in :data:`SCHEMES` in one integration.

    The same variational equation as :func:`leading_error` (one copy of e₁ per scheme riding on one
    solution y and one Jacobian per evaluation); the tests check it against that function.
    """
    schemes = list(SCHEMES)
    n, m = len(y0), len(schemes)
    coef = np.array([SCHEMES[s] for s in schemes])

    def rhs(t, z):
        y = z[:n]
        fy = f(t, y)
        J = jacobian(f, t, y)
        ydd = J @ fy
        out = [fy]
        for i in range(m):
            src = np.empty(n)
            src[:n_pos] = coef[i, 0] * fy[n_pos:]
            src[n_pos:] = coef[i, 1] * ydd[n_pos:]
            out.append(J @ z[n * (i + 1): n * (i + 2)] + src)
        return np.concatenate(out)

    edges = sorted({0.0, float(times[-1]), *[b for b in (breakpoints or []) if 0 < b < times[-1]]})
    z = np.concatenate([np.asarray(y0, float), np.zeros(n * m)])
    res = np.empty((len(times), n * m))
    for a, b in zip(edges[:-1], edges[1:]):
        inside = (times >= a) & (times <= b)
        sol = solve_ivp(rhs, (a, b), z, method="DOP853", rtol=1e-10, atol=1e-13, dense_output=True)
        if inside.any():
            res[inside] = sol.sol(times[inside]).T[:, n:]
        z = sol.y[:, -1]
    return {s: res[:, n * i: n * (i + 1)] for i, s in enumerate(schemes)}


def roundoff(steps: int, scale: float) -> float:
    """A bound on accumulated rounding: 4 ε per operation on a quantity of size ``scale``, per step."""
    return 4 * np.finfo(float).eps * max(steps, 1) * max(scale, 1.0)
