"""The 2D rigid body and the hovercraft (slides §1.6).

State (x, v, Ω, ω): position (m), velocity (m/s), angle (rad), angular velocity (rad/s).
Semi-implicit Euler on both:  v ← v + f/m dt,  x ← x + v dt,  ω ← ω + τ/I dt,  Ω ← Ω + ω dt.

The hovercraft (``CHovercraft::simulate``), each step:
F = Σ R(Ω) fᵢ over the thrusters that are on,  τ = Σ (rᵢ × fᵢ)_z  (both in the local frame),
F −= k_d v,  τ −= k_d ω, then the update above.  Mass 1 kg, inertia 1 kg·m², k_d = 0.5 on the slides.
The thrusters (name, rᵢ, fᵢ) are the scene's: the scenario file lists them (the slides' five).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbm import mutation

#: (name, r local m, f local N) of one thruster
Thruster = tuple[str, tuple[float, float], tuple[float, float]]


def thrusters_from(params: list[dict]) -> tuple[Thruster, ...]:
    """The thrusters of a request (``[{name, position, force}, …]``) as (name, r, f), in their order."""
    return tuple((t["name"], (float(t["position"][0]), float(t["position"][1])),
                  (float(t["force"][0]), float(t["force"][1]))) for t in params)


def rotation(angle_rad: float) -> NDArray[np.float64]:
    """R(Ω) taking local vectors to world vectors."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, -s], [s, c]])


def cross_z(r: ArrayLike, f: ArrayLike) -> float:
    """(r × f)_z = r_x f_y − r_y f_x, N·m."""
    return float(r[0] * f[1] - r[1] * f[0])


@dataclass
class RigidBody2D:
    mass: float = 1.0  # kg
    inertia: float = 1.0  # kg·m²
    x: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))
    v: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))
    angle: float = 0.0
    omega: float = 0.0

    def __post_init__(self) -> None:
        if not (self.mass > 0 and self.inertia > 0):
            raise ValueError(f"mass and inertia must be positive, got {self.mass} kg, {self.inertia} kg·m²")
        self.x = np.array(self.x, dtype=float)
        self.v = np.array(self.v, dtype=float)

    def integrate(self, force_world_n: NDArray[np.float64], torque_n_m: float, dt: float) -> None:
        """One semi-implicit Euler step under a net force (world frame) and torque."""
        self.v = self.v + (dt / self.mass) * force_world_n
        self.x = self.x + dt * self.v
        self.omega = self.omega + (dt / self.inertia) * torque_n_m
        self.angle = self.angle + dt * self.omega


@dataclass
class Hovercraft(RigidBody2D):
    """The slides' hovercraft: thrusters (the slides have five), linear drag k_d on v and on ω."""

    drag: float = 0.5  # k_d, N·s/m on v and N·m·s on ω
    thrusters: tuple[Thruster, ...] = ()
    applied_torque: float = 0.0  # extra constant torque, N·m (the constant-torque scenario)
    on: dict[str, bool] = field(default_factory=dict)

    def switch_thruster(self, name: str, state: bool) -> None:
        if name not in {e[0] for e in self.thrusters}:
            raise ValueError(f"unknown thruster {name!r}")
        self.on[name] = state

    def forces(self) -> tuple[NDArray[np.float64], float]:
        """(F world, τ) before integration, including drag, exactly in the slides' order."""
        force = np.zeros(2)
        torque = self.applied_torque
        R = rotation(self.angle)
        for name, r, f in self.thrusters:
            if self.on.get(name, False):
                force = force + R @ np.asarray(f)
                torque += cross_z(r, f)
        force = force - self.drag * self.v
        torque += -self.drag * self.omega
        return force, torque

    def simulate(self, dt: float) -> None:
        """One step of ``CHovercraft::simulate`` with the thrusters that are on (:func:`fly`)."""
        on = {name for name, state in self.on.items() if state}
        fly(self, lambda _k: on, dt, 1)


#: one recorded state: (step k, x, y, vx, vy, Ω, ω) after k steps
State = tuple[int, float, float, float, float, float, float]


def fly(craft: Hovercraft, on_at_step: Callable[[int], set[str]], dt: float, steps: int,
        recorded: dict[int, int] | None = None) -> list[State]:
    """``steps`` steps of ``CHovercraft::simulate`` (module docstring) in floats, leaving ``craft`` in the
    final state; ``on_at_step(k)`` gives the thrusters on at step k = 0 … steps − 1.  Returns the state after
    each step k of ``recorded`` (step → the sample it is recorded as), labelled with its sample.

    The arithmetic is the slides' in their order (F = Σ R(Ω)f − k_d·v, τ = τ₀ + Σ (r × f)_z − k_d·ω, then
    v, x, ω, Ω); the mistake operators' sites (:mod:`pbm.mutation`) change one thing of it when grading asks.
    """
    m, inertia = craft.mass, craft.inertia
    c_both = mutation.coef("hover.drag")
    kd_v = craft.drag * mutation.coef("hover.drag_v") * c_both
    kd_w = craft.drag * mutation.coef("hover.drag_w") * c_both
    applied = craft.applied_torque * mutation.coef("hover.applied")
    frame = mutation.variant("hover.rotate")  # None, "local", "inverse", "degrees"
    # R(Ω)·f with one of its mistakes (in place, a term's sign), or None for the slides' (inline: the hot loop)
    rotate = mutation.rotate2("hover.rotation") if mutation.variant("hover.rotation") else None
    swapped = mutation.variant("hover.torque") == "swapped"
    world_torque = mutation.variant("hover.torque_frame") == "world"
    update = mutation.variant("hover.update")  # None, "explicit", "explicit_x", "explicit_angle", "taylor", …
    law = mutation.variant("hover.drag_law")  # None, "quadratic_v", "quadratic": −k_d·|v|·v for −k_d·v
    moment = mutation.variant("hover.inertia")  # None, "mass", "dropped"
    if moment == "mass":
        inertia = m
    elif moment == "dropped":
        inertia = 1.0
    if mutation.variant("hover.mass") == "dropped":
        m = 1.0
    old_x, old_angle = update in ("explicit", "explicit_x"), update in ("explicit", "explicit_angle")
    mean_x, mean_angle = update in ("trapezoid", "trapezoid_x"), update in ("trapezoid", "trapezoid_angle")
    # each thruster: (name, r, f local, its torque (r × f)_z in the body frame)
    table = [(name, r, f, (r[1] * f[0] - r[0] * f[1]) if swapped else (r[0] * f[1] - r[1] * f[0]))
             for name, r, f in craft.thrusters]
    if mutation.variant("hover.torque_term") == "sign":  # (r_x·f_y + r_y·f_x)
        table = [(name, r, f, r[0] * f[1] + r[1] * f[0]) for name, r, f, _tq in table]
    if mutation.variant("hover.torque_sign") == "magnitude":
        table = [(name, r, f, abs(tq)) for name, r, f, tq in table]
    x, y = float(craft.x[0]), float(craft.x[1])
    vx, vy = float(craft.v[0]), float(craft.v[1])
    angle, omega = float(craft.angle), float(craft.omega)
    rows: list[State] = []
    recorded = recorded or {}
    if 0 in recorded:
        rows.append((recorded[0], x, y, vx, vy, angle, omega))
    for k in range(steps):
        on = on_at_step(k)
        if frame == "local":
            c, s = 1.0, 0.0
        else:
            turn = angle * (math.pi / 180.0) if frame == "degrees" else angle
            c, s = float(np.cos(turn)), float(np.sin(turn))
            if frame == "inverse":
                s = -s
        fx = fy = 0.0
        torque = applied
        for name, r, f, tq in table:
            if name in on:
                if rotate is None:
                    wx, wy = c * f[0] - s * f[1], s * f[0] + c * f[1]  # R(Ω)·f
                else:
                    wx, wy = rotate(c, s, f[0], f[1])
                fx += wx
                fy += wy
                torque += (r[0] * wy - r[1] * wx) if world_torque else tq
        if law is None:
            fx = fx - kd_v * vx
            fy = fy - kd_v * vy
            torque += -kd_w * omega
        else:
            speed = math.hypot(vx, vy)
            fx, fy = fx - kd_v * speed * vx, fy - kd_v * speed * vy
            torque += -kd_w * (abs(omega) if law == "quadratic" else 1.0) * omega
        ovx, ovy, oomega = vx, vy, omega
        if update != "stale_v":
            vx = vx + (dt / m) * fx
            vy = vy + (dt / m) * fy
        if mean_x:
            x, y = x + dt * 0.5 * (ovx + vx), y + dt * 0.5 * (ovy + vy)
        elif update == "taylor":  # (x ← x + v·dt + ½·(F/m)·dt², with the new v)
            x, y = x + dt * vx + 0.5 * dt * (dt / m) * fx, y + dt * vy + 0.5 * dt * (dt / m) * fy
        else:
            x = x + dt * (ovx if old_x else vx)
            y = y + dt * (ovy if old_x else vy)
        omega = oomega if update == "stale_omega" else omega + (dt / inertia) * torque
        angle = angle + dt * (0.5 * (oomega + omega) if mean_angle else oomega if old_angle else omega)
        if k + 1 in recorded:
            rows.append((recorded[k + 1], x, y, vx, vy, angle, omega))
    craft.x, craft.v, craft.angle, craft.omega = np.array([x, y]), np.array([vx, vy]), angle, omega
    return rows


def thrusters_on_at(schedule: list[dict], t_s: float) -> set[str]:
    """Thrusters on at time t for a schedule ``[{start, end, thrusters = [...]}, ...]`` (start ≤ t < end)."""
    on: set[str] = set()
    for seg in schedule:
        if seg["start"] <= t_s < seg["end"]:
            on.update(seg["thrusters"])
    return on


def schedule_at_step(schedule: list[dict], dt: float) -> Callable[[int], set[str]]:
    """The thrusters on at step k (time t = k·dt, before the step: :func:`thrusters_on_at`), with the
    schedule's sites of the mistake operators (:mod:`pbm.mutation`): the time one step off, a bound
    included or excluded, or the segments' ends ignored."""
    late = mutation.shift("hover.switch_time")
    bound = mutation.variant("hover.schedule")  # None, "end_included", "start_excluded", "no_end"
    rules = {None: lambda a, t, b: a <= t < b, "end_included": lambda a, t, b: a <= t <= b,
             "start_excluded": lambda a, t, b: a < t <= b, "no_end": lambda a, t, b: a <= t}
    if late == 0 and bound is None:
        return lambda k: thrusters_on_at(schedule, k * dt)
    inside = rules[bound]

    def on(k: int) -> set[str]:
        t = (k + late) * dt
        return {name for seg in schedule if inside(seg["start"], t, seg["end"]) for name in seg["thrusters"]}
    return on
