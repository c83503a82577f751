// The planning problem the harness writes for the peer driver (bench/harness/peers.py).
//
// A plain text file, one record a line ("#" starts a comment):
//
//   rksp-peer-problem 1
//   bounds XMIN YMIN ZMIN XMAX YMAX ZMAX        (m, NED, z = depth)
//   clearance C                                  (m from every obstacle surface)
//   start X Y Z YAW PITCH                        (m, rad)
//   start_closed_loop S0 ... S18                 (the simulator's 19 closed-loop states)
//   goal X Y Z RADIUS                            (m)
//   speed U                                      (m/s, the planning speed)
//   limits YAW_RATE PITCH_RATE PITCH             (rad/s, rad/s, rad)
//   depth_margin M                               (m the depth command keeps inside bounds)
//   step_library PATH FUNCTION DT                (compiled closed-loop step, its step in s)
//   sphere X Y Z R
//   cylinder X Y Z R HEIGHT                      (vertical axis, centre at mid-height)
//   box X Y Z SX SY SZ YAW                       (full edge lengths, yaw about the vertical)
//
// Any malformed line is an error naming the line number and what was wrong.
#pragma once

#include <array>
#include <stdexcept>
#include <string>
#include <vector>

namespace peer {

enum class Shape { Sphere, Cylinder, Box };

struct Obstacle {
    Shape shape;
    std::array<double, 3> center{};
    std::array<double, 3> size{};  // box: full edges; cylinder: radius, radius, height
    double radius = 0.0;           // sphere and cylinder
    double yaw = 0.0;              // box
};

struct Problem {
    std::array<double, 3> bounds_min{}, bounds_max{};
    double clearance = 0.0;
    std::array<double, 3> start{};
    double start_yaw = 0.0, start_pitch = 0.0;
    std::vector<double> start_closed_loop;  // 19 values, when the closed-loop model is used
    std::array<double, 3> goal{};
    double goal_radius = 0.0;
    double speed = 1.54;
    double yaw_rate_max = 0.0, pitch_rate_max = 0.0, pitch_max = 0.0;
    double depth_margin = 2.0;
    std::string step_library, step_function;
    double step_dt = 0.1;
    std::vector<Obstacle> obstacles;
};

class ProblemError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// Parse the problem file at `path`; throws ProblemError naming the line and the reason.
Problem read_problem(const std::string& path);

}  // namespace peer
