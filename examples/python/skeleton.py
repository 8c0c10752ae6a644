"""Start here: a submission skeleton for the pbm/1 protocol (docs/protocol.md), standard library only.

The grader calls ``run(request)`` once per request.  ``request["model"]`` names the lecture model,
``request["params"]`` holds its inputs (SI units), and time-stepped models also give ``dt``, ``steps``
and ``sample_steps`` (the steps at which to record the state, starting with 0 and ending with ``steps``).
Return ``{"values": {...}, "trajectory": {...}}`` with the keys listed in each function below.

Every function raises NotImplementedError until you write it: the grader then reports "not implemented"
for that model and scores it zero, and grades the rest.

Run one model:   pbm run free_fall --engine student:skeleton.py
Grade all:       pbm grade skeleton.py           (feedback in grading-out/submissions/skeleton/feedback.html)
"""

import math  # noqa: F401  (you will need it)

C = 299_792_458.0  # speed of light, m/s


def particle(req):
    """Free fall / projectile (slides 1.2, 1.3): semi-implicit Euler from params x0, v0 under params g.

    Each step: v ← v + g·dt, then x ← x + v·dt (with the new v).
    values: final_position, final_velocity (3-vectors)
    trajectory: t, position, velocity at every step listed in req["sample_steps"] (including 0)
    """
    raise NotImplementedError


def particle_system(req):
    """The explosion (1.2): every particle starts at params x0 with its own velocity from
    params initial_velocities (n × 3), under params g, for req["steps"] steps of req["dt"].

    values: final_position and final_velocity (means over the particles), final_positions (n × 3)
    """
    raise NotImplementedError


def bouncing_ball(req):
    """The slides' bounce (1.3): after each step, if y < 0 then y ← −e·y and, if vy < 0, vy ← −e·vy
    (e = params restitution; that is an impact at time k·dt, unless the ball was lying on the ground when
    the step began: y ≤ 0 and vy = 0, as with e = 0).  An apex is recorded when vy turns from
    > 0 to ≤ 0 after the first impact: the highest y since the last impact.

    values: apex_heights, impact_times (the first params n_apex of each), final_position, final_velocity
    trajectory: t, position, velocity
    """
    raise NotImplementedError


def rigid_body_2d(req):
    """The hovercraft (1.6).  The thrusters arrive in params thrusters, each {name, position r (where the
    force acts), force f}, in the local frame (the slides' five in every catalog scenario).  A thruster is
    on at step k if a segment of params schedule has start ≤ k·dt < end and lists it under "thrusters".
    Each step: F = Σ R(Ω)f, τ = applied_torque + Σ (r × f)_z, F −= kd·v, τ −= kd·ω, then
    v ← v + F/m·dt, x ← x + v·dt, ω ← ω + τ/I·dt, Ω ← Ω + ω·dt.

    values: final_position, final_velocity ((x, y, 0)), final_angle, final_angular_velocity
    trajectory: t, position, velocity, angle, angular_velocity
    """
    raise NotImplementedError


def rigid_body_3d(req):
    """Torque-free rotation (1.5): ω ← ω + dt·I⁻¹(−ω × Iω) (body frame, I = params inertia_diagonal),
    then turn the orientation by the new ω·dt.

    values: final_angular_velocity, final_quaternion ((w, x, y, z), w ≥ 0)
    trajectory: t, omega_body, quaternion
    """
    raise NotImplementedError


def inertia(req):
    """Principal moments (1.5) of params shape with params mass and radius / length / size.

    values: inertia_diagonal ((I_xx, I_yy, I_zz); the laminae disc, ring, rectangle lie in the x–y plane)
    """
    raise NotImplementedError


def center_of_mass(req):
    """c = Σ mᵢcᵢ / Σ mᵢ (1.1) for params positions and masses.  values: center_of_mass, total_mass"""
    raise NotImplementedError


def newton(req):
    """Newton's second law, torque and angular momentum (1.1, 1.5).

    values: net_force = Σ forces, acceleration = net_force / mass, linear_momentum = mass·velocity,
    torque = Σ application_points × forces, angular_momentum = Σ particle_positions × particle_masses·particle_velocities
    """
    raise NotImplementedError


def time_dilation(req):
    """Δt_e = Δt / √(1 − v²/c²) (1.1) for params v and interval Δt.  Careful: at v = 1 m/s, 1 − v²/c²
    is 1 in floating point.  values: dilated_interval, dilation_excess (Δt_e − Δt)"""
    raise NotImplementedError


def light_clock(req):
    """The light clock (1.1): a photon between mirrors params mirror_distance apart on a ship moving at
    params v, traced in the Earth frame for params ticks round trips.

    values: dilated_interval (Earth-frame period of one tick), proper_interval (2L/c),
    photon_speed_error (max | |u| − c | / c), mirror_miss (max |x_photon − x_mirror| at the reflections)
    """
    raise NotImplementedError


def stopwatch(req):
    """The StopWatch (1.1) driven by params events [{t (s), event: start|stop|pause|resume|frame}].

    The course's CStopWatch: start is ignored while started; pause records the pause time; resume moves the
    start and the last check forward by the pause; stop resumes first if paused; checkAndComputeDT is 0
    when not started or paused (the last check left alone), else now − last check.
    values (µs): frame_dt_us and total_elapsed_us at each frame event (checkAndComputeDT and the elapsed
    time, pauses excluded), elapsed_us (the elapsed time after the last event, pauses excluded)
    """
    raise NotImplementedError


MODELS = {f.__name__: f for f in (particle, particle_system, bouncing_ball, rigid_body_2d, rigid_body_3d,
                                  inertia, center_of_mass, newton, time_dilation, light_clock, stopwatch)}


def run(request):
    """The protocol's entry point: one request in, one response out."""
    model = MODELS.get(request["model"])
    if model is None:
        return {"error": f"not implemented: {request['model']}"}
    return model(request)
