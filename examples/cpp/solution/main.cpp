// main.cpp — a complete, correct C++17 submission for the pbm/1 protocol (docs/protocol.md).
//
// The grader runs bin/solution once per request: the request arrives as one JSON object on stdin, the
// response goes to stdout as one JSON object.  Print anything else (debugging) on stderr.
//
// Build: make          Try: echo '{...request...}' | bin/solution
// Grade: pbm grade examples/cpp/solution

#include <cstdio>
#include <string>

#include "json.hpp"
#include "models.hpp"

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
    Json err = Json::object();
    err.set("error", Json("not implemented: " + model));
    return err;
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
