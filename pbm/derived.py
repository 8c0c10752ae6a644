"""Parameters derived from a scenario's declared ones before any implementation sees the request.

Derivation happens once, in the harness, so that every implementation (including a student's C++
program, which cannot reproduce numpy's random generator) receives the same concrete inputs:

- ``particle_system``: ``initial_velocities`` (n×3, m/s) drawn from ``seed`` by the slides' explosion
  distribution (:func:`reference_impl.kinematics.explosion_velocities`);
- ``rigid_body_3d``: ``inertia_diagonal`` (kg·m²) of the scenario's uniform box, m(b²+c², a²+c², a²+b²)/12.
"""

from __future__ import annotations

from typing import Any


def derive(model: str, params: dict[str, Any]) -> dict[str, Any]:
    out = dict(params)
    if model == "particle_system" and "initial_velocities" not in out:
        from reference_impl.kinematics import explosion_velocities

        out["initial_velocities"] = explosion_velocities(
            out["n"], out["seed"], out["speed_min"], out["speed_max"], out["lift"]).tolist()
    if model == "rigid_body_3d" and "inertia_diagonal" not in out:
        a, b, c = out["size"]
        m = out["mass"]
        out["inertia_diagonal"] = [m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12]
    return out
