"""Particles integrated with the slides' semi-implicit Euler (§1.3), with the slides' ground bounce.

Each step:  v ← v + a dt;  x ← x + v dt  (the new velocity moves the position).
Bounce on y = 0 (``CParticle::simulate``): if y < 0 then y ← −e y and, if v_y < 0, v_y ← −e v_y
(e = 0.9 on the slides).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbm import mutation


class ParticleSystem:
    """n particles of equal mass under a uniform acceleration; arrays are (n, 3), SI units.

    ``restitution=None`` means no ground.  Vectorised: one step costs a few numpy operations on
    (n, 3) arrays whatever n is.
    """

    def __init__(self, positions_m: ArrayLike, velocities_m_s: ArrayLike, gravity_m_s2: ArrayLike,
                 restitution: float | None = None) -> None:
        self.x = np.array(positions_m, dtype=float).reshape(-1, 3)
        self.v = np.array(velocities_m_s, dtype=float).reshape(-1, 3)
        if self.x.shape != self.v.shape:
            raise ValueError(f"positions {self.x.shape} and velocities {self.v.shape} differ in shape")
        self.g = np.asarray(gravity_m_s2, dtype=float).reshape(3)
        self.restitution = restitution
        self.bounces = np.zeros(len(self.x), dtype=int)
        # mistake operators (pbm.mutation): the slides' step unless grading asks for a mutant
        update = mutation.variant("euler.update")  # None, "explicit", "taylor"
        self._explicit = update == "explicit"
        self._taylor = update == "taylor"
        self._shared = len(self.x) > 1 and mutation.variant("system.positions") == "shared"
        self._gravity = mutation.coef("euler.gravity")
        self._reflect = mutation.variant("bounce.reflect") if restitution is not None else None
        self._rebound = mutation.variant("bounce.rebound") if restitution is not None else None
        self._bounce_first = restitution is not None and mutation.variant("bounce.order") == "before_move"
        self._mutated = self._explicit or self._taylor or self._shared or self._gravity != 1.0

    def step(self, dt: float) -> None:
        """One semi-implicit Euler step of dt seconds, then the slides' bounce."""
        if self._bounce_first:  # (a mistake operator: the bounce at the start of the step, before the move)
            self._bounce()
            self._mutated_step(dt)
            return
        if self._mutated:
            self._mutated_step(dt)
        else:
            self.v += self.g * dt
            self.x += self.v * dt
        if self.restitution is not None:
            self._bounce()

    def _mutated_step(self, dt: float) -> None:
        """The step with one of its sites changed: the gravity term's coefficient, or x moved first."""
        if self._explicit:
            self.x += self.v * dt
        self.v += self.g * (self._gravity * dt)
        if self._shared:  # (one list for every particle: each particle's move lands on all of them)
            self.x += self.v.sum(axis=0) * dt
        elif self._taylor:  # (x ← x + v·dt + ½·g·dt², with the new v)
            self.x += self.v * dt + 0.5 * self.g * (self._gravity * dt * dt)
        elif not self._explicit:
            self.x += self.v * dt

    def step_many(self, dt: float, n: int) -> None:
        """n steps of dt seconds; the hot loop of the models without a ground is in place."""
        if self.restitution is not None or self._mutated:
            for _ in range(n):
                self.step(dt)
            return
        v, x, gdt = self.v, self.x, self.g * dt
        for _ in range(n):
            v += gdt
            x += v * dt

    def _bounce(self) -> None:
        e = self.restitution
        below = self.x[:, 1] < 0
        if below.any():
            if self._reflect is None:
                self.x[below, 1] *= -e
            elif self._reflect == "no_e":
                self.x[below, 1] *= -1.0
            falling = below & (self.v[:, 1] < 0)
            if self._rebound is None:
                self.v[falling, 1] *= -e
            else:
                self.v[falling, 1] *= {"twice": -e * e, "no_e": -1.0}[self._rebound]
            self.bounces += falling


class Particle(ParticleSystem):
    """One particle: the slides' ``CParticle`` (position and velocity as 3-vectors)."""

    def __init__(self, position_m: ArrayLike, velocity_m_s: ArrayLike, gravity_m_s2: ArrayLike,
                 restitution: float | None = None) -> None:
        super().__init__([position_m], [velocity_m_s], gravity_m_s2, restitution)

    @property
    def position(self) -> NDArray[np.float64]:
        return self.x[0]

    @property
    def velocity(self) -> NDArray[np.float64]:
        return self.v[0]
