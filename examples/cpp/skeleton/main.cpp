// main.cpp — start here: a C++17 submission skeleton for the pbm/1 protocol (docs/protocol.md).
//
// The grader runs bin/solution once per request: one JSON request on stdin, one JSON response on stdout
// (debugging output goes to stderr).  `make` must build bin/solution.  json.hpp reads and writes JSON.
//
// Every model answers {"error": "not implemented"} until you write it: the grader reports that and
// scores the model zero, and grades the rest.  Fill in the functions one at a time; the keys each must
// return are listed above it (and in docs/protocol.md).
//
// Build: make        Try: pbm run free_fall --engine student:.        Grade: pbm grade .

#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "json.hpp"

using Vec3 = std::array<double, 3>;

static Json not_implemented(const std::string& model) {
    Json err = Json::object();
    err.set("error", Json("not implemented: " + model));
    return err;
}

[[maybe_unused]] static Json response(Json values, Json trajectory = Json()) {
    Json out = Json::object();
    out.set("values", std::move(values));
    if (trajectory.type() != Json::Type::Null) out.set("trajectory", std::move(trajectory));
    return out;
}

// Free fall / projectile: semi-implicit Euler from params x0, v0 under params g.
// Each step: v <- v + g*dt, then x <- x + v*dt with the NEW v.
// values: final_position, final_velocity; trajectory: t, position, velocity at req["sample_steps"].
static Json particle(const Json& req) {
    (void)req;
    // Example of the response's shape:
    //   Json values = Json::object(); values.set("final_position", Json(x)); ...
    //   Json traj = Json::object(); traj.set("t", Json(ts)); traj.set("position", Json(xs)); ...
    //   return response(values, traj);
    return not_implemented("particle");
}

// The explosion: every particle from params x0 with its own velocity (params initial_velocities, n x 3).
// values: final_position, final_velocity (means), final_positions (n x 3).
static Json particle_system(const Json&) { return not_implemented("particle_system"); }

// The bounce: after each step, if y < 0 then y <- -e*y and, if vy < 0, vy <- -e*vy (an impact at k*dt,
// unless the ball was lying on the ground when the step began: y <= 0 and vy == 0, as with e = 0).
// An apex (highest y since the last impact) is recorded when vy turns from > 0 to <= 0 after the first impact.
// values: apex_heights, impact_times (first params n_apex), final_position, final_velocity;
// trajectory: t, position, velocity.
static Json bouncing_ball(const Json&) { return not_implemented("bouncing_ball"); }

// The hovercraft: the thrusters arrive in params thrusters ({name, position r, force f}, local frame); a
// schedule segment {start, end, thrusters} switches its thrusters on for start <= t < end.
// F = sum R(angle) f, tau = applied_torque + sum (r x f)_z over the thrusters on at k*dt,
// F -= kd*v, tau -= kd*omega, then v += F/m*dt, x += v*dt, omega += tau/I*dt, angle += omega*dt.
// values: final_position, final_velocity ((x, y, 0)), final_angle, final_angular_velocity;
// trajectory: t, position, velocity, angle, angular_velocity.
static Json rigid_body_2d(const Json&) { return not_implemented("rigid_body_2d"); }

// Torque-free rotation: omega += dt * I^-1 (-(omega x I omega)), then the orientation by the new omega*dt.
// values: final_angular_velocity, final_quaternion (w, x, y, z); trajectory: t, omega_body, quaternion.
static Json rigid_body_3d(const Json&) { return not_implemented("rigid_body_3d"); }

// Principal moments of params shape. values: inertia_diagonal (the laminae lie in the x-y plane).
static Json inertia(const Json&) { return not_implemented("inertia"); }

// c = sum m_i c_i / sum m_i. values: center_of_mass, total_mass.
static Json center_of_mass(const Json&) { return not_implemented("center_of_mass"); }

// values: net_force, acceleration, linear_momentum, torque, angular_momentum.
static Json newton(const Json&) { return not_implemented("newton"); }

// dt_e = dt / sqrt(1 - v^2/c^2) (careful at v << c). values: dilated_interval, dilation_excess.
static Json time_dilation(const Json&) { return not_implemented("time_dilation"); }

// values: dilated_interval, proper_interval, photon_speed_error, mirror_miss.
static Json light_clock(const Json&) { return not_implemented("light_clock"); }

// values (microseconds): frame_dt_us, total_elapsed_us (per frame event), elapsed_us.
static Json stopwatch(const Json&) { return not_implemented("stopwatch"); }

static Json answer(const Json& req) {
    const std::string& model = req["model"].string();
    if (model == "particle") return particle(req);
    if (model == "particle_system") return particle_system(req);
    if (model == "bouncing_ball") return bouncing_ball(req);
    if (model == "rigid_body_2d") return rigid_body_2d(req);
    if (model == "rigid_body_3d") return rigid_body_3d(req);
    if (model == "inertia") return inertia(req);
    if (model == "center_of_mass") return center_of_mass(req);
    if (model == "newton") return newton(req);
    if (model == "time_dilation") return time_dilation(req);
    if (model == "light_clock") return light_clock(req);
    if (model == "stopwatch") return stopwatch(req);
    return not_implemented(model);
}

int main() {
    std::string text;
    char buf[65536];
    for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, stdin)) > 0;) text.append(buf, n);
    try {
        std::printf("%s\n", answer(Json::parse(text)).dump().c_str());
    } catch (const std::exception& e) {
        Json err = Json::object();
        err.set("error", Json(std::string("bad request: ") + e.what()));
        std::printf("%s\n", err.dump().c_str());
        return 1;
    }
    return 0;
}
