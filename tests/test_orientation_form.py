"""The form of the 3D body's turn is the student's (docs/protocol.md, ``rigid_body_3d``): the slides give Euler's
step for ω and "turn the orientation by the new ω"; an exact rotation, a normalised first-order quaternion step
and the polar factor of R·(1 + [ω·dt]×) all keep full marks on every case of the default rubric (the spec's
``latitude`` bounds what the form can change: c·θ³ per step, c ≤ 1/3), while a turn by the old ω or a first-order
step without its ½ loses the fidelity point.

The answers come from an integrator written here with numpy, independent of the reference and of the mutants.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_grading_support import default_plan

from grading.scoring import grade_cases
from pbm.protocol import Result


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def _from_matrix(R: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return np.array([w, x, y, z])


def _turn(form: str, q: np.ndarray, w: np.ndarray, dt: float) -> np.ndarray:
    """q turned by the body-frame ω over dt, in one of several forms (each normalised)."""
    if form == "exact":
        th = np.linalg.norm(w) * dt
        dq = np.array([np.cos(th / 2), *(np.sin(th / 2) * w / np.linalg.norm(w))]) if th > 0 else np.eye(4)[0]
        out = _qmul(q, dq)
    elif form == "first_order":
        out = q + 0.5 * dt * _qmul(q, np.array([0.0, *w]))
    elif form == "no_half":  # a mistake: the ½ of q̇ = ½·q ⊗ (0, ω) left out
        out = q + dt * _qmul(q, np.array([0.0, *w]))
    else:
        raise ValueError(form)
    return out / np.linalg.norm(out)


def _polar_turn(R: np.ndarray, w: np.ndarray, dt: float) -> np.ndarray:
    """R ← R·(1 + [ω·dt]×), then its nearest rotation (the polar factor, by SVD)."""
    x, y, z = w * dt
    u, _, vt = np.linalg.svd(R @ np.array([[1, -z, y], [z, 1, -x], [-y, x, 1]]))
    return u @ vt


def _answer(request, form: str, old_omega: bool = False) -> Result:
    p, dt = request.params, request.dt
    inertia = np.asarray(p["inertia_diagonal"], dtype=float)
    w = np.asarray(p["omega0"], dtype=float)
    q, R = np.array([1.0, 0.0, 0.0, 0.0]), np.eye(3)
    samples = set(request.sample_steps())
    t, omega, quat = [0.0], [w.tolist()], [q.tolist()]
    for k in range(1, request.steps + 1):
        new = w + dt * (-np.cross(w, inertia * w)) / inertia
        if form == "polar":
            R = _polar_turn(R, w if old_omega else new, dt)
        else:
            q = _turn(form, q, w if old_omega else new, dt)
        w = new
        if form == "polar" and (k in samples or k == request.steps):
            q = _from_matrix(R)
        if k in samples:
            t.append(k * dt)
            omega.append(w.tolist())
            quat.append((q if q[0] >= 0 else -q).tolist())
    final = (q if q[0] >= 0 else -q).tolist()
    return Result("student", "test", {"final_angular_velocity": w.tolist(), "final_quaternion": final},
                  {"t": t, "omega_body": omega, "quaternion": quat})


def _graded(form: str, old_omega: bool = False) -> list[dict]:
    plan = default_plan()
    cases = [c for c in plan.cases if c.model == "rigid_body_3d"]
    assert cases, "the default rubric grades the 3D body"
    outcomes = {c.spec.name: _answer(c.request, form, old_omega) for c in cases}
    return grade_cases(plan, outcomes, names=set(outcomes))


@pytest.mark.parametrize("form", ["exact", "first_order", "polar"])
def test_every_consistent_form_of_the_turn_keeps_full_marks(form):
    for g in _graded(form):
        assert g["score"] == pytest.approx(g["max_score"]), (form, g["name"], g.get("fidelity"), g.get("accuracy"))
        assert g["mistake"] is None, (form, g["name"], g["mistake"])


@pytest.mark.parametrize("form,old_omega", [("exact", True), ("no_half", False)])
def test_a_wrong_turn_loses_the_fidelity_point(form, old_omega):
    graded = _graded(form, old_omega)
    assert all(g["fidelity"] is not None for g in graded)
    assert any(not g["fidelity"]["passed"] for g in graded), [(g["name"], g["fidelity"]) for g in graded]
