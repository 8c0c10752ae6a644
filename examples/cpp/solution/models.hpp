// models.hpp — the lecture's models (Physics-based modeling, Part 1), one function per protocol model.
//
// Each function takes the request (docs/protocol.md) and returns the response {"values": ..., "trajectory": ...}.
// Everything that moves uses the lecture's semi-implicit Euler: v <- v + a*dt, then x <- x + v*dt with
// the NEW velocity.  The order of the floating-point operations follows examples/python/solution.py, so
// both give the same numbers to the last bit.

#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "json.hpp"

using Vec3 = std::array<double, 3>;

const double C = 299792458.0;  // speed of light, m/s

inline Vec3 vec3(const Json& j) { return {j[0].number(), j[1].number(), j[2].number()}; }
inline Vec3 cross(const Vec3& a, const Vec3& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

// Which steps are reported: request.sample_steps (0, stride, 2*stride, ..., steps).
inline std::vector<bool> sample_mask(const Json& req) {
    std::vector<bool> mask(static_cast<std::size_t>(req["steps"].number()) + 1, false);
    for (const Json& k : req["sample_steps"].items()) mask[static_cast<std::size_t>(k.number())] = true;
    return mask;
}

inline Json response(Json values, Json trajectory = Json()) {
    Json out = Json::object();
    out.set("values", std::move(values));
    if (trajectory.type() != Json::Type::Null) out.set("trajectory", std::move(trajectory));
    return out;
}

// -- 1.2 / 1.3: particles ---------------------------------------------------------------------------

// One step of semi-implicit Euler: the velocity first, then the position with the new velocity.
inline void step_particle(Vec3& x, Vec3& v, const Vec3& g, double dt) {
    for (int i = 0; i < 3; ++i) v[i] = v[i] + g[i] * dt;
    for (int i = 0; i < 3; ++i) x[i] = x[i] + v[i] * dt;
}

inline Json particle(const Json& req) {
    const Json& p = req["params"];
    double dt = req["dt"].number();
    int steps = static_cast<int>(req["steps"].number());
    Vec3 x = vec3(p["x0"]), v = vec3(p["v0"]), g = vec3(p["g"]);
    std::vector<bool> sample = sample_mask(req);
    std::vector<double> ts{0.0};
    std::vector<Vec3> xs{x}, vs{v};
    for (int k = 1; k <= steps; ++k) {
        step_particle(x, v, g, dt);
        if (sample[k]) { ts.push_back(k * dt); xs.push_back(x); vs.push_back(v); }
    }
    Json values = Json::object(), traj = Json::object();
    values.set("final_position", Json(x));
    values.set("final_velocity", Json(v));
    traj.set("t", Json(ts));
    traj.set("position", Json(xs));
    traj.set("velocity", Json(vs));
    return response(values, traj);
}

// The explosion: every particle starts at x0 with its own velocity (given in the request).
inline Json particle_system(const Json& req) {
    const Json& p = req["params"];
    double dt = req["dt"].number();
    int steps = static_cast<int>(req["steps"].number());
    Vec3 g = vec3(p["g"]);
    std::vector<Vec3> xs, vs;
    for (const Json& v0 : p["initial_velocities"].items()) { xs.push_back(vec3(p["x0"])); vs.push_back(vec3(v0)); }
    for (int k = 0; k < steps; ++k)
        for (std::size_t i = 0; i < xs.size(); ++i) step_particle(xs[i], vs[i], g, dt);
    Vec3 mx{0, 0, 0}, mv{0, 0, 0};
    for (int j = 0; j < 3; ++j) {
        for (std::size_t i = 0; i < xs.size(); ++i) { mx[j] += xs[i][j]; mv[j] += vs[i][j]; }
        mx[j] /= xs.size();
        mv[j] /= xs.size();
    }
    Json values = Json::object();
    values.set("final_position", Json(mx));
    values.set("final_velocity", Json(mv));
    values.set("final_positions", Json(xs));
    return response(values);
}

// The slides' CParticle::simulate: after the step, if y < 0 then y <- -e*y and, if vy < 0, vy <- -e*vy.
inline Json bouncing_ball(const Json& req) {
    const Json& p = req["params"];
    double dt = req["dt"].number(), e = p["restitution"].number();
    int steps = static_cast<int>(req["steps"].number());
    std::size_t n_apex = static_cast<std::size_t>(p["n_apex"].number());
    Vec3 x = vec3(p["x0"]), v = vec3(p["v0"]), g = vec3(p["g"]);
    std::vector<bool> sample = sample_mask(req);
    std::vector<double> ts{0.0}, apexes, impacts;
    std::vector<Vec3> xs{x}, vs{v};
    double top = x[1], prev_vy = v[1];
    for (int k = 1; k <= steps; ++k) {
        bool lying = x[1] <= 0 && v[1] == 0;  // on the ground at rest (e = 0): its flips are not impacts
        step_particle(x, v, g, dt);
        bool impact = false;
        if (x[1] < 0) {
            x[1] = -e * x[1];
            if (v[1] < 0) { v[1] = -e * v[1]; impact = !lying; }
        }
        if (impact) impacts.push_back(k * dt);
        if (prev_vy > 0 && v[1] <= 0 && !impacts.empty()) apexes.push_back(top);  // rising -> falling after an impact
        top = impact ? x[1] : std::max(top, x[1]);
        prev_vy = v[1];
        if (sample[k]) { ts.push_back(k * dt); xs.push_back(x); vs.push_back(v); }
    }
    if (apexes.size() > n_apex) apexes.resize(n_apex);
    if (impacts.size() > n_apex) impacts.resize(n_apex);
    Json values = Json::object(), traj = Json::object();
    values.set("apex_heights", Json(apexes));
    values.set("impact_times", Json(impacts));
    values.set("final_position", Json(x));
    values.set("final_velocity", Json(v));
    traj.set("t", Json(ts));
    traj.set("position", Json(xs));
    traj.set("velocity", Json(vs));
    return response(values, traj);
}

// -- 1.6: the 2D rigid body and the hovercraft (the slides' Hovercraft.cpp) -------------------------

struct Thruster { std::string name; double rx, ry, fx, fy; };  // where the force acts and the force (local frame)

// The request's thrusters: params thrusters = [{name, position [x, y], force [x, y]}, ...].
inline std::vector<Thruster> thrusters_of(const Json& p) {
    std::vector<Thruster> out;
    for (const Json& t : p["thrusters"].items())
        out.push_back({t["name"].string(), t["position"][0].number(), t["position"][1].number(),
                       t["force"][0].number(), t["force"][1].number()});
    return out;
}

// Thrusters on at time t: a segment {start, end, thrusters} switches its thrusters on for start <= t < end
// (a schedule of an earlier version of the protocol names them under "engines").
inline std::vector<std::string> thrusters_on(const Json& schedule, double t) {
    std::vector<std::string> on;
    for (const Json& seg : schedule.items())
        if (seg["start"].number() <= t && t < seg["end"].number())
            for (const Json& e : seg[seg.has("thrusters") ? "thrusters" : "engines"].items()) on.push_back(e.string());
    return on;
}

inline bool contains(const std::vector<std::string>& names, const std::string& name) {
    return std::find(names.begin(), names.end(), name) != names.end();
}

inline Json rigid_body_2d(const Json& req) {
    const Json& p = req["params"];
    double dt = req["dt"].number();
    int steps = static_cast<int>(req["steps"].number());
    double m = p["mass"].number(), inertia = p["inertia"].number(), kd = p["kd"].number();
    double x[2] = {p["x0"][0].number(), p["x0"][1].number()}, v[2] = {p["v0"][0].number(), p["v0"][1].number()};
    double angle = p["angle0"].number(), omega = p["omega0"].number();
    const std::vector<Thruster> thrusters = thrusters_of(p);
    std::vector<bool> sample = sample_mask(req);
    std::vector<double> ts{0.0}, angles{angle}, omegas{omega};
    std::vector<Vec3> xs{{x[0], x[1], 0.0}}, vs{{v[0], v[1], 0.0}};
    for (int k = 0; k < steps; ++k) {
        std::vector<std::string> on = thrusters_on(p["schedule"], k * dt);
        double c = std::cos(angle), s = std::sin(angle);
        double fx = 0.0, fy = 0.0, torque = p["applied_torque"].number();
        for (const Thruster& en : thrusters) {
            if (!contains(on, en.name)) continue;
            fx += c * en.fx - s * en.fy;  // the local force turned into the world frame
            fy += s * en.fx + c * en.fy;
            torque += en.rx * en.fy - en.ry * en.fx;  // (r x f)_z in the local frame
        }
        fx -= kd * v[0];  // linear drag on v
        fy -= kd * v[1];
        torque += -kd * omega;  // and on omega
        v[0] = v[0] + (dt / m) * fx;
        v[1] = v[1] + (dt / m) * fy;
        x[0] = x[0] + dt * v[0];
        x[1] = x[1] + dt * v[1];
        omega = omega + (dt / inertia) * torque;
        angle = angle + dt * omega;
        if (sample[k + 1]) {
            ts.push_back((k + 1) * dt);
            xs.push_back({x[0], x[1], 0.0});
            vs.push_back({v[0], v[1], 0.0});
            angles.push_back(angle);
            omegas.push_back(omega);
        }
    }
    Json values = Json::object(), traj = Json::object();
    values.set("final_position", Json(Vec3{x[0], x[1], 0.0}));
    values.set("final_velocity", Json(Vec3{v[0], v[1], 0.0}));
    values.set("final_angle", Json(angle));
    values.set("final_angular_velocity", Json(omega));
    traj.set("t", Json(ts));
    traj.set("position", Json(xs));
    traj.set("velocity", Json(vs));
    traj.set("angle", Json(angles));
    traj.set("angular_velocity", Json(omegas));
    return response(values, traj);
}

// -- 1.5: rotation in 3D, torque-free ---------------------------------------------------------------

using Quat = std::array<double, 4>;  // (w, x, y, z)

inline Quat quat_mul(const Quat& a, const Quat& b) {
    return {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3], a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1], a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]};
}

// q <- q * exp(omega*dt/2): rotate by |omega|*dt about the body axis omega, then renormalise.
inline Quat quat_step(const Quat& q, const Vec3& w, double dt) {
    double th = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]) * dt;
    Quat dq;
    if (th < 1e-12) dq = {1.0, 0.5 * w[0] * dt, 0.5 * w[1] * dt, 0.5 * w[2] * dt};
    else {
        double k = std::sin(th / 2) / (th / dt);
        dq = {std::cos(th / 2), w[0] * k, w[1] * k, w[2] * k};
    }
    Quat r = quat_mul(q, dq);
    double n = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3]);
    for (double& c : r) c /= n;
    return r;
}

inline Quat positive(Quat q) {
    if (q[0] < 0) for (double& c : q) c = -c;
    return q;
}

// Euler's equations I*alpha = tau - omega x (I omega) with tau = 0: omega <- omega + dt*alpha, then the
// orientation with the new omega.
inline Json rigid_body_3d(const Json& req) {
    const Json& p = req["params"];
    double dt = req["dt"].number();
    int steps = static_cast<int>(req["steps"].number());
    Vec3 I = vec3(p["inertia_diagonal"]), w = vec3(p["omega0"]);
    Quat q{1.0, 0.0, 0.0, 0.0};
    std::vector<bool> sample = sample_mask(req);
    std::vector<double> ts{0.0};
    std::vector<Vec3> ws{w};
    std::vector<Quat> qs{q};
    for (int k = 1; k <= steps; ++k) {
        Vec3 iw{I[0] * w[0], I[1] * w[1], I[2] * w[2]};
        Vec3 gyro = cross(w, iw);
        for (int i = 0; i < 3; ++i) w[i] = w[i] + dt * ((0.0 - gyro[i]) / I[i]);
        q = quat_step(q, w, dt);
        if (sample[k]) { ts.push_back(k * dt); ws.push_back(w); qs.push_back(positive(q)); }
    }
    Json values = Json::object(), traj = Json::object();
    values.set("final_angular_velocity", Json(w));
    values.set("final_quaternion", Json(positive(q)));
    traj.set("t", Json(ts));
    traj.set("omega_body", Json(ws));
    traj.set("quaternion", Json(qs));
    return response(values, traj);
}

// -- 1.5: moments of inertia ------------------------------------------------------------------------

inline Json inertia(const Json& req) {
    const Json& p = req["params"];
    const std::string& shape = p["shape"].string();
    double m = p["mass"].number();
    Vec3 I;
    if (shape == "sphere") { double r = p["radius"].number(); I.fill(2.0 / 5.0 * m * r * r); }
    else if (shape == "shell") { double r = p["radius"].number(); I.fill(2.0 / 3.0 * m * r * r); }
    else if (shape == "cylinder") {  // the slides: I_xx = I_yy = m r^2/4 + m l^2/12, I_zz = m r^2/2
        double r = p["radius"].number(), l = p["length"].number();
        double ixx = m * r * r / 4 + m * l * l / 12;
        I = {ixx, ixx, m * r * r / 2};
    } else if (shape == "box") {
        double a = p["size"][0].number(), b = p["size"][1].number(), c = p["size"][2].number();
        I = {m / 12 * (b * b + c * c), m / 12 * (a * a + c * c), m / 12 * (a * a + b * b)};
    } else if (shape == "rod") { double l = p["length"].number(); I = {m * l * l / 12, m * l * l / 12, 0.0}; }
    else if (shape == "capsule") {  // a cylinder plus two hemispherical caps, uniform density
        const double pi = std::acos(-1.0);
        double r = p["radius"].number(), l = p["length"].number();
        double v_cyl = pi * r * r * l, v_caps = 4.0 / 3.0 * pi * r * r * r;
        double m_cyl = m * v_cyl / (v_cyl + v_caps), m_caps = m * v_caps / (v_cyl + v_caps);
        double d = l / 2 + 3 * r / 8;  // each cap's centre of mass from the capsule's centre
        double ixx = m_cyl * (r * r / 4 + l * l / 12) + m_caps * (83.0 / 320.0 * r * r + d * d);
        I = {ixx, ixx, m_cyl * r * r / 2 + m_caps * 2.0 / 5.0 * r * r};
    } else if (shape == "disc") { double r = p["radius"].number(); I = {m * r * r / 4, m * r * r / 4, m * r * r / 2}; }
    else if (shape == "ring") { double r = p["radius"].number(); I = {m * r * r / 2, m * r * r / 2, m * r * r}; }
    else if (shape == "rectangle") {  // a lamina in the x-y plane, sides a along x, b along y
        double a = p["size"][0].number(), b = p["size"][1].number();
        I = {m * b * b / 12, m * a * a / 12, m * (a * a + b * b) / 12};
    } else {
        Json err = Json::object();
        err.set("error", Json("not implemented: shape " + shape));
        return err;
    }
    Json values = Json::object();
    values.set("inertia_diagonal", Json(I));
    return response(values);
}

// -- 1.1: mass, centre of mass, Newton's second law, torque and angular momentum -------------------

inline Json center_of_mass(const Json& req) {
    const Json& p = req["params"];
    std::vector<double> masses = p["masses"].numbers();
    double total = 0.0;
    for (double m : masses) total += m;
    Vec3 weighted{0, 0, 0};
    for (std::size_t i = 0; i < masses.size(); ++i) {
        Vec3 c = vec3(p["positions"][i]);
        for (int j = 0; j < 3; ++j) weighted[j] = weighted[j] + masses[i] * c[j];
    }
    Json values = Json::object();
    values.set("center_of_mass", Json(Vec3{weighted[0] / total, weighted[1] / total, weighted[2] / total}));
    values.set("total_mass", Json(total));
    return response(values);
}

inline Json newton(const Json& req) {
    const Json& p = req["params"];
    double m = p["mass"].number();
    Vec3 net{0, 0, 0}, torque{0, 0, 0}, H{0, 0, 0};
    const auto& forces = p["forces"].items();
    for (std::size_t i = 0; i < forces.size(); ++i) {
        Vec3 f = vec3(forces[i]), t = cross(vec3(p["application_points"][i]), f);
        for (int j = 0; j < 3; ++j) { net[j] += f[j]; torque[j] += t[j]; }
    }
    for (std::size_t i = 0; i < p["particle_masses"].size(); ++i) {
        double mi = p["particle_masses"][i].number();
        Vec3 vi = vec3(p["particle_velocities"][i]), mv{mi * vi[0], mi * vi[1], mi * vi[2]};
        Vec3 h = cross(vec3(p["particle_positions"][i]), mv);
        for (int j = 0; j < 3; ++j) H[j] += h[j];
    }
    Vec3 vel = vec3(p["velocity"]);
    Json values = Json::object();
    values.set("net_force", Json(net));
    values.set("acceleration", Json(Vec3{net[0] / m, net[1] / m, net[2] / m}));
    values.set("linear_momentum", Json(Vec3{m * vel[0], m * vel[1], m * vel[2]}));
    values.set("torque", Json(torque));
    values.set("angular_momentum", Json(H));
    return response(values);
}

// -- 1.1: time ----------------------------------------------------------------------------------------

// dt_e = dt / sqrt(1 - v^2/c^2) without losing digits: s = sqrt((c - v)(c + v))/c (c - v is exact near c),
// and dt_e - dt = dt * beta^2 / (s (1 + s)) has no subtraction at all.  Written as on the slides,
// 1 - v^2/c^2 rounds to 1 for v << c and dt_e - dt comes out as 0.
inline Json time_dilation(const Json& req) {
    const Json& p = req["params"];
    double v = p["v"].number(), dt = p["interval"].number();
    double b = v / C;
    double s = std::sqrt((C - v) * (C + v)) / C;
    Json values = Json::object();
    values.set("dilated_interval", Json(dt / s));
    values.set("dilation_excess", Json(dt * (b * b) / (s * (1.0 + s))));
    return response(values);
}

// Trace the photon between the mirrors in the Earth frame, leg by leg.
inline Json light_clock(const Json& req) {
    const Json& p = req["params"];
    double L = p["mirror_distance"].number(), v = p["v"].number();
    int ticks = static_cast<int>(p["ticks"].number());
    double b = v / C;
    double uy = C * std::sqrt((1.0 - b) * (1.0 + b)), ux = v;
    double t = 0, x = 0, y = 0, speed_err = 0, miss = 0;
    bool up = true;
    for (int leg = 0; leg < 2 * ticks; ++leg) {
        double target = up ? L : 0.0;
        double dt_leg = std::fabs(target - y) / uy;
        speed_err = std::max(speed_err, std::fabs(std::hypot(ux, uy) - C) / C);
        t += dt_leg;
        x += ux * dt_leg;
        y = target;
        miss = std::max(miss, std::fabs(x - v * t));
        up = !up;
    }
    Json values = Json::object();
    values.set("dilated_interval", Json(t / ticks));
    values.set("proper_interval", Json(2 * L / C));
    values.set("photon_speed_error", Json(speed_err));
    values.set("mirror_miss", Json(miss));
    return response(values);
}

// The course's CStopWatch, on a scripted clock (seconds); readings in microseconds.
class StopWatch {
    bool started_ = false, paused_ = false;
    double start_ = 0, end_ = 0, pause_at_ = 0, last_check_ = 0;
public:
    void start(double now) { if (!started_) { start_ = last_check_ = now; started_ = true; paused_ = false; } }
    void pause(double now) { if (started_ && !paused_) { paused_ = true; pause_at_ = now; } }
    void resume(double now) {  // the pause does not count: move the start and the last check past it
        if (!paused_) return;
        start_ += now - pause_at_;
        last_check_ += now - pause_at_;
        paused_ = false;
    }
    void stop(double now) {
        if (!started_) return;
        if (paused_) resume(now);
        end_ = now;
        started_ = false;
    }
    double elapsed_us(double now) const {  // getElapsedTime: pauses excluded
        double end = started_ ? (paused_ ? pause_at_ : now) : end_;
        return (end - start_) * 1e6;
    }
    double check_and_compute_dt_us(double now) {
        if (!started_ || paused_) return 0.0;
        double dt = now - last_check_;
        last_check_ = now;
        return dt * 1e6;
    }
};

inline Json stopwatch(const Json& req) {
    StopWatch watch;
    std::vector<double> dts, totals;
    double now = 0.0;
    for (const Json& ev : req["params"]["events"].items()) {
        now = ev["t"].number();
        const std::string& kind = ev["event"].string();
        if (kind == "frame") { dts.push_back(watch.check_and_compute_dt_us(now)); totals.push_back(watch.elapsed_us(now)); }
        else if (kind == "start") watch.start(now);
        else if (kind == "stop") watch.stop(now);
        else if (kind == "pause") watch.pause(now);
        else if (kind == "resume") watch.resume(now);
        else throw std::runtime_error("unknown stopwatch event " + kind);
    }
    Json values = Json::object();
    values.set("frame_dt_us", Json(dts));
    values.set("total_elapsed_us", Json(totals));
    values.set("elapsed_us", Json(watch.elapsed_us(now)));
    return response(values);
}
