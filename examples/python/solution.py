"""A complete, correct submission for the pbm/1 protocol (docs/protocol.md), standard library only.

The grader calls ``run(request)`` once per request and expects a dict
``{"values": {...}, "trajectory": {...}}``.  Every model follows the lecture (Physics-based modeling,
Part 1): semi-implicit Euler — v ← v + a·dt, then x ← x + v·dt with the *new* v — for everything that
moves, the slides' bounce, the hovercraft with the request's thrusters and linear drag, and the StopWatch.

Try it:  pbm run free_fall --engine student:examples/python/solution.py
Grade it: pbm grade examples/python/solution.py
"""

import math

C = 299_792_458.0  # speed of light, m/s

# -- small vector helpers (3-vectors as lists) -----------------------------------------------------


def add(a, b):
    return [a[0] + b[0], a[1] + b[1], a[2] + b[2]]


def scale(s, a):
    return [s * a[0], s * a[1], s * a[2]]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


# -- 1.2 / 1.3: particles ----------------------------------------------------------------------------


def step_particle(x, v, g, dt):
    """One step of the lecture's semi-implicit Euler: velocity first, then position with the new velocity."""
    v = [v[0] + g[0] * dt, v[1] + g[1] * dt, v[2] + g[2] * dt]
    x = [x[0] + v[0] * dt, x[1] + v[1] * dt, x[2] + v[2] * dt]
    return x, v


def particle(req):
    p, dt = req["params"], req["dt"]
    x, v, g = list(p["x0"]), list(p["v0"]), p["g"]
    samples = set(req["sample_steps"])
    traj = {"t": [0.0], "position": [x], "velocity": [v]}
    for k in range(1, req["steps"] + 1):
        x, v = step_particle(x, v, g, dt)
        if k in samples:
            traj["t"].append(k * dt)
            traj["position"].append(x)
            traj["velocity"].append(v)
    return {"values": {"final_position": x, "final_velocity": v}, "trajectory": traj}


def particle_system(req):
    """The explosion: every particle starts at x0 with its own velocity (given in the request)."""
    p, dt = req["params"], req["dt"]
    xs = [list(p["x0"]) for _ in p["initial_velocities"]]
    vs = [list(v) for v in p["initial_velocities"]]
    for _ in range(req["steps"]):
        for i in range(len(xs)):
            xs[i], vs[i] = step_particle(xs[i], vs[i], p["g"], dt)
    n = len(xs)
    mean_x = [sum(x[j] for x in xs) / n for j in range(3)]
    mean_v = [sum(v[j] for v in vs) / n for j in range(3)]
    return {"values": {"final_position": mean_x, "final_velocity": mean_v, "final_positions": xs}}


def bouncing_ball(req):
    """The slides' CParticle::simulate: after the step, if y < 0 then y ← −e·y and, if vy < 0, vy ← −e·vy
    (an impact, unless the ball was lying on the ground when the step began: y ≤ 0 and vy = 0)."""
    p, dt, e = req["params"], req["dt"], req["params"]["restitution"]
    x, v, g = list(p["x0"]), list(p["v0"]), p["g"]
    samples = set(req["sample_steps"])
    traj = {"t": [0.0], "position": [x], "velocity": [v]}
    apexes, impacts = [], []
    top, prev_vy = x[1], v[1]
    for k in range(1, req["steps"] + 1):
        lying = x[1] <= 0 and v[1] == 0  # on the ground at rest (e = 0): its flips are not impacts
        x, v = step_particle(x, v, g, dt)
        impact = False
        if x[1] < 0:
            x[1] = -e * x[1]
            if v[1] < 0:
                v[1] = -e * v[1]
                impact = not lying
        if impact:
            impacts.append(k * dt)
        if prev_vy > 0 >= v[1] and impacts:  # rising → falling after an impact: the highest point is an apex
            apexes.append(top)
        top = x[1] if impact else max(top, x[1])
        prev_vy = v[1]
        if k in samples:
            traj["t"].append(k * dt)
            traj["position"].append(list(x))
            traj["velocity"].append(list(v))
    n = p["n_apex"]
    return {"values": {"apex_heights": apexes[:n], "impact_times": impacts[:n],
                       "final_position": x, "final_velocity": v}, "trajectory": traj}


# -- 1.6: the 2D rigid body and the hovercraft ------------------------------------------------------

def thrusters_of(params):
    """The request's thrusters as (name, r, f): where each force acts and the force, in the local frame."""
    return [(t["name"], t["position"], t["force"]) for t in params["thrusters"]]


def thrusters_on(schedule, t):
    """Thrusters on at time t: a segment {start, end, thrusters} is on for start ≤ t < end (a schedule of an
    earlier version of the protocol names them under "engines")."""
    on = set()
    for seg in schedule:
        if seg["start"] <= t < seg["end"]:
            on.update(seg.get("thrusters", seg.get("engines", [])))
    return on


def rigid_body_2d(req):
    """CHovercraft::simulate: F = Σ R(Ω)f, τ = Σ (r × f)_z, F −= k v, τ −= k ω, then semi-implicit Euler."""
    p, dt = req["params"], req["dt"]
    m, inertia, kd = p["mass"], p["inertia"], p["kd"]
    x, v = list(p["x0"]), list(p["v0"])
    angle, omega = p["angle0"], p["omega0"]
    thrusters = thrusters_of(p)
    samples = set(req["sample_steps"])
    traj = {"t": [0.0], "position": [[x[0], x[1], 0.0]], "velocity": [[v[0], v[1], 0.0]],
            "angle": [angle], "angular_velocity": [omega]}
    for k in range(req["steps"]):
        on = thrusters_on(p["schedule"], k * dt)
        c, s = math.cos(angle), math.sin(angle)
        fx, fy, torque = 0.0, 0.0, p["applied_torque"]
        for name, r, f in thrusters:
            if name in on:
                fx += c * f[0] - s * f[1]  # the local force turned into the world frame
                fy += s * f[0] + c * f[1]
                torque += r[0] * f[1] - r[1] * f[0]  # (r × f)_z in the local frame
        fx -= kd * v[0]  # linear drag on v
        fy -= kd * v[1]
        torque += -kd * omega  # and on ω
        v = [v[0] + (dt / m) * fx, v[1] + (dt / m) * fy]
        x = [x[0] + dt * v[0], x[1] + dt * v[1]]
        omega = omega + (dt / inertia) * torque
        angle = angle + dt * omega
        if k + 1 in samples:
            traj["t"].append((k + 1) * dt)
            traj["position"].append([x[0], x[1], 0.0])
            traj["velocity"].append([v[0], v[1], 0.0])
            traj["angle"].append(angle)
            traj["angular_velocity"].append(omega)
    return {"values": {"final_position": [x[0], x[1], 0.0], "final_velocity": [v[0], v[1], 0.0],
                       "final_angle": angle, "final_angular_velocity": omega}, "trajectory": traj}


# -- 1.5: rotation in 3D (torque-free) --------------------------------------------------------------


def quat_mul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return [aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw]


def quat_step(q, w, dt):
    """q ← q ⊗ exp(ω·dt/2): rotate by ω·dt about the body axis ω (exact for the step), renormalised."""
    th = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]) * dt  # a diverging run gives inf, not OverflowError
    if not math.isfinite(th):
        return [math.nan] * 4
    if th < 1e-12:
        dq = [1.0, 0.5 * w[0] * dt, 0.5 * w[1] * dt, 0.5 * w[2] * dt]
    else:
        k = math.sin(th / 2) / (th / dt)
        dq = [math.cos(th / 2), w[0] * k, w[1] * k, w[2] * k]
    q = quat_mul(q, dq)
    n = math.sqrt(sum(c * c for c in q))
    return [c / n for c in q]


def positive(q):
    return q if q[0] >= 0 else [-c for c in q]


def rigid_body_3d(req):
    """Euler's equations I·α = τ − ω × Iω with τ = 0: ω ← ω + dt·α, then the orientation with the new ω."""
    p, dt = req["params"], req["dt"]
    inertia = p["inertia_diagonal"]
    w = list(p["omega0"])
    q = [1.0, 0.0, 0.0, 0.0]
    samples = set(req["sample_steps"])
    traj = {"t": [0.0], "omega_body": [w], "quaternion": [q]}
    for k in range(1, req["steps"] + 1):
        iw = [inertia[0] * w[0], inertia[1] * w[1], inertia[2] * w[2]]
        gyro = cross(w, iw)
        alpha = [(0.0 - gyro[0]) / inertia[0], (0.0 - gyro[1]) / inertia[1], (0.0 - gyro[2]) / inertia[2]]
        w = [w[0] + dt * alpha[0], w[1] + dt * alpha[1], w[2] + dt * alpha[2]]
        q = quat_step(q, w, dt)
        if k in samples:
            traj["t"].append(k * dt)
            traj["omega_body"].append(w)
            traj["quaternion"].append(positive(q))
    return {"values": {"final_angular_velocity": w, "final_quaternion": positive(q)}, "trajectory": traj}


# -- 1.5: moments of inertia -------------------------------------------------------------------------


def inertia(req):
    p = req["params"]
    shape, m = p["shape"], p["mass"]
    if shape == "sphere":
        i = 2 / 5 * m * p["radius"] ** 2
        moments = [i, i, i]
    elif shape == "shell":
        i = 2 / 3 * m * p["radius"] ** 2
        moments = [i, i, i]
    elif shape == "cylinder":  # the slides: I_xx = I_yy = ¼mr² + 1/12·ml², I_zz = ½mr²
        r, length = p["radius"], p["length"]
        ixx = m * r ** 2 / 4 + m * length ** 2 / 12
        moments = [ixx, ixx, m * r ** 2 / 2]
    elif shape == "box":
        a, b, c = p["size"]
        moments = [m / 12 * (b * b + c * c), m / 12 * (a * a + c * c), m / 12 * (a * a + b * b)]
    elif shape == "rod":
        i = m * p["length"] ** 2 / 12
        moments = [i, i, 0.0]
    elif shape == "capsule":  # a cylinder plus two hemispherical caps, uniform density
        r, length = p["radius"], p["length"]
        v_cyl, v_caps = math.pi * r * r * length, 4 / 3 * math.pi * r ** 3
        m_cyl, m_caps = m * v_cyl / (v_cyl + v_caps), m * v_caps / (v_cyl + v_caps)
        d = length / 2 + 3 * r / 8  # each cap's centre of mass from the capsule's centre
        ixx = m_cyl * (r * r / 4 + length * length / 12) + m_caps * (83 / 320 * r * r + d * d)
        moments = [ixx, ixx, m_cyl * r * r / 2 + m_caps * 2 / 5 * r * r]
    elif shape == "disc":  # a lamina in the x–y plane: I_xx = I_yy = I_zz/2 (perpendicular axes)
        moments = [m * p["radius"] ** 2 / 4] * 2 + [m * p["radius"] ** 2 / 2]
    elif shape == "ring":
        moments = [m * p["radius"] ** 2 / 2] * 2 + [m * p["radius"] ** 2]
    elif shape == "rectangle":  # sides a along x, b along y
        a, b = p["size"]
        moments = [m * b * b / 12, m * a * a / 12, m * (a * a + b * b) / 12]
    else:
        return {"error": f"not implemented: shape {shape}"}
    return {"values": {"inertia_diagonal": moments}}


# -- 1.1: mass, centre of mass, Newton's second law, torque and angular momentum -------------------


def center_of_mass(req):
    p = req["params"]
    total = sum(p["masses"])
    weighted = [0.0, 0.0, 0.0]
    for m, c in zip(p["masses"], p["positions"]):
        weighted = add(weighted, scale(m, c))
    return {"values": {"center_of_mass": [w / total for w in weighted],
                       "total_mass": total}}


def newton(req):
    p = req["params"]
    net = [0.0, 0.0, 0.0]
    for f in p["forces"]:
        net = add(net, f)
    torque = [0.0, 0.0, 0.0]
    for r, f in zip(p["application_points"], p["forces"]):
        torque = add(torque, cross(r, f))
    momentum = [0.0, 0.0, 0.0]
    for r, m, v in zip(p["particle_positions"], p["particle_masses"], p["particle_velocities"]):
        momentum = add(momentum, cross(r, scale(m, v)))
    return {"values": {"net_force": net, "acceleration": [f / p["mass"] for f in net],
                       "linear_momentum": scale(p["mass"], p["velocity"]), "torque": torque,
                       "angular_momentum": momentum}}


# -- 1.1: time ------------------------------------------------------------------------------------


def time_dilation(req):
    """Δt_e = Δt/√(1 − v²/c²), computed so that no digits are lost at any speed 0 ≤ v < c.

    Written as on the slides, 1 − v²/c² rounds to 1 for v ≪ c (the difference Δt_e − Δt is lost) and
    cancels near c.  Here s = √(1 − v²/c²) = √((c − v)(c + v))/c (c − v is exact near c), and
    Δt_e − Δt = Δt·β²/(s(1 + s)) has no subtraction at all.
    """
    p = req["params"]
    v, dt = p["v"], p["interval"]
    b = v / C
    s = math.sqrt((C - v) * (C + v)) / C
    return {"values": {"dilated_interval": dt / s, "dilation_excess": dt * (b * b) / (s * (1.0 + s))}}


def light_clock(req):
    """Trace the photon between the mirrors in the Earth frame, leg by leg."""
    p = req["params"]
    L, v, ticks = p["mirror_distance"], p["v"], p["ticks"]
    b = v / C
    uy, ux = C * math.sqrt((1.0 - b) * (1.0 + b)), v
    t = x = y = 0.0
    up, speed_err, miss = True, 0.0, 0.0
    for _ in range(2 * ticks):
        target = L if up else 0.0
        leg = abs(target - y) / uy
        speed_err = max(speed_err, abs(math.hypot(ux, uy) - C) / C)
        t, x, y = t + leg, x + ux * leg, target
        miss = max(miss, abs(x - v * t))
        up = not up
    return {"values": {"dilated_interval": t / ticks, "proper_interval": 2 * L / C,
                       "photon_speed_error": speed_err, "mirror_miss": miss}}


class StopWatch:
    """The course's CStopWatch, on a scripted clock (seconds); readings in µs."""

    def __init__(self):
        self.started = self.paused = False
        self.start_t = self.end_t = self.pause_t = self.last_check = 0.0

    def start(self, now):
        if not self.started:
            self.start_t = self.last_check = now
            self.started, self.paused = True, False

    def pause(self, now):
        if self.started and not self.paused:
            self.paused, self.pause_t = True, now

    def resume(self, now):
        if self.paused:  # the pause does not count: move the start and the last check past it
            self.start_t += now - self.pause_t
            self.last_check += now - self.pause_t
            self.paused = False

    def stop(self, now):
        if self.started:
            if self.paused:
                self.resume(now)
            self.end_t, self.started = now, False

    def elapsed_us(self, now):
        """getElapsedTime: to the end (or to now, or to the pause), pauses excluded."""
        end = (self.pause_t if self.paused else now) if self.started else self.end_t
        return (end - self.start_t) * 1e6

    def check_and_compute_dt_us(self, now):
        if not self.started or self.paused:
            return 0.0
        dt, self.last_check = now - self.last_check, now
        return dt * 1e6


def stopwatch(req):
    watch, dts, totals, now = StopWatch(), [], [], 0.0
    for ev in req["params"]["events"]:
        now, kind = ev["t"], ev["event"]
        if kind == "frame":
            dts.append(watch.check_and_compute_dt_us(now))
            totals.append(watch.elapsed_us(now))
        elif kind in ("start", "stop", "pause", "resume"):
            getattr(watch, kind)(now)
        else:
            return {"error": f"unknown stopwatch event {kind!r}"}
    return {"values": {"frame_dt_us": dts, "total_elapsed_us": totals, "elapsed_us": watch.elapsed_us(now)}}


MODELS = {f.__name__: f for f in (particle, particle_system, bouncing_ball, rigid_body_2d, rigid_body_3d,
                                  inertia, center_of_mass, newton, time_dilation, light_clock, stopwatch)}


def run(request):
    """The protocol's entry point: one request in, one response out."""
    model = MODELS.get(request["model"])
    if model is None:
        return {"error": f"not implemented: {request['model']}"}
    return model(request)
