"""Minimal reference implementation of the course's Part 1 models (numpy), faithful to the slides.

Modules, in lecture order:

- :mod:`reference_impl.mass` — mass and centre of mass (§1.1)
- :mod:`reference_impl.newton` — net force, acceleration, momentum, torque, angular momentum (§1.1, §1.5)
- :mod:`reference_impl.stopwatch`, :mod:`reference_impl.dilation`, :mod:`reference_impl.light_clock` — time (§1.1)
- :mod:`reference_impl.kinematics` — constant acceleration, the explosion (§1.2)
- :mod:`reference_impl.particles`, :mod:`reference_impl.simulator` — semi-implicit Euler, bounce, lifecycle (§1.3)
- :mod:`reference_impl.inertia` — moments of inertia, numerical and closed form (§1.5)
- :mod:`reference_impl.rigid2d` — the 2D rigid body and the hovercraft (§1.6)
- :mod:`reference_impl.rigid3d` — a 3D rigid body for torque-free rotation
- :mod:`reference_impl.engine` — answers the harness's requests with the above
"""
