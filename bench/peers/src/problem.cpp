// Reading the problem file (format in problem.hpp).
#include "problem.hpp"

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

namespace peer {
namespace {

// The numbers of one record: exactly `count` finite numbers after the keyword.
std::vector<double> numbers(std::istringstream& in, std::size_t count, const std::string& where) {
    std::vector<double> values;
    std::string token;
    while (in >> token) {
        try {
            std::size_t used = 0;
            double value = std::stod(token, &used);
            if (used != token.size() || !std::isfinite(value)) {
                throw std::invalid_argument(token);
            }
            values.push_back(value);
        } catch (const std::exception&) {
            throw ProblemError(where + ": not a finite number: '" + token + "'");
        }
    }
    if (values.size() != count) {
        throw ProblemError(where + ": expected " + std::to_string(count) + " numbers, got " +
                           std::to_string(values.size()));
    }
    return values;
}

std::array<double, 3> triple(const std::vector<double>& v, std::size_t at) {
    return {v[at], v[at + 1], v[at + 2]};
}

void positive(double value, const std::string& what, const std::string& where) {
    if (value <= 0.0) {
        throw ProblemError(where + ": " + what + " must be positive, got " +
                           std::to_string(value));
    }
}

void record(Problem& p, const std::string& key, std::istringstream& in,
            const std::string& where) {
    if (key == "bounds") {
        auto v = numbers(in, 6, where);
        p.bounds_min = triple(v, 0);
        p.bounds_max = triple(v, 3);
        for (int i = 0; i < 3; ++i) {
            if (p.bounds_max[i] <= p.bounds_min[i]) {
                throw ProblemError(where + ": bounds max must exceed min on axis " +
                                   std::to_string(i));
            }
        }
    } else if (key == "clearance") {
        p.clearance = numbers(in, 1, where)[0];
    } else if (key == "start") {
        auto v = numbers(in, 5, where);
        p.start = triple(v, 0);
        p.start_yaw = v[3];
        p.start_pitch = v[4];
    } else if (key == "start_closed_loop") {
        p.start_closed_loop = numbers(in, 19, where);
    } else if (key == "goal") {
        auto v = numbers(in, 4, where);
        p.goal = triple(v, 0);
        p.goal_radius = v[3];
        positive(p.goal_radius, "goal radius", where);
    } else if (key == "speed") {
        p.speed = numbers(in, 1, where)[0];
        positive(p.speed, "speed", where);
    } else if (key == "limits") {
        auto v = numbers(in, 3, where);
        p.yaw_rate_max = v[0];
        p.pitch_rate_max = v[1];
        p.pitch_max = v[2];
        for (double x : v) positive(x, "every limit", where);
    } else if (key == "depth_margin") {
        p.depth_margin = numbers(in, 1, where)[0];
    } else if (key == "step_library") {
        if (!(in >> p.step_library >> p.step_function)) {
            throw ProblemError(where + ": expected PATH FUNCTION DT");
        }
        p.step_dt = numbers(in, 1, where)[0];
        positive(p.step_dt, "step dt", where);
    } else if (key == "sphere") {
        auto v = numbers(in, 4, where);
        positive(v[3], "radius", where);
        p.obstacles.push_back({Shape::Sphere, triple(v, 0), {v[3], v[3], v[3]}, v[3], 0.0});
    } else if (key == "cylinder") {
        auto v = numbers(in, 5, where);
        positive(v[3], "radius", where);
        positive(v[4], "height", where);
        p.obstacles.push_back({Shape::Cylinder, triple(v, 0), {v[3], v[3], v[4]}, v[3], 0.0});
    } else if (key == "box") {
        auto v = numbers(in, 7, where);
        for (int i = 3; i < 6; ++i) positive(v[i], "box size", where);
        p.obstacles.push_back({Shape::Box, triple(v, 0), triple(v, 3), 0.0, v[6]});
    } else {
        throw ProblemError(where + ": unknown record '" + key + "'");
    }
}

}  // namespace

Problem read_problem(const std::string& path) {
    std::ifstream file(path);
    if (!file) throw ProblemError(path + ": cannot open");
    Problem p;
    std::string line;
    std::map<std::string, bool> seen;
    int number = 0;
    bool header = false;
    while (std::getline(file, line)) {
        ++number;
        auto hash = line.find('#');
        if (hash != std::string::npos) line.erase(hash);
        std::istringstream in(line);
        std::string key;
        if (!(in >> key)) continue;
        std::string where = path + ":" + std::to_string(number);
        if (!header) {
            std::string version;
            if (key != "rksp-peer-problem" || !(in >> version) || version != "1") {
                throw ProblemError(where + ": expected the header 'rksp-peer-problem 1'");
            }
            header = true;
            continue;
        }
        record(p, key, in, where);
        seen[key] = true;
    }
    for (const char* needed : {"bounds", "start", "goal", "limits"}) {
        if (!seen[needed]) throw ProblemError(path + ": missing record '" + needed + "'");
    }
    return p;
}

}  // namespace peer
