// The two vehicle models OMPL's control planners plan with.
//
// kinematic:   state (x, y, z, yaw, pitch); controls (yaw rate, pitch rate) within the
//              vehicle's rate limits; constant surge at the planning speed; pitch held
//              within +-pitch_max (it saturates there); RK4, sub-steps <= 0.25 s.
//              x' = u cos(pitch) cos(yaw), y' = u cos(pitch) sin(yaw),
//              z' = -u sin(pitch) (NED: nose up climbs), yaw' = r, pitch' = q.
// closed-loop: the project's own 6-DOF vehicle under its autopilot, one step of the
//              compiled CasADi closed-loop step (rksp.dynamics.simulator, dlopen'ed from
//              the library the harness names); state = the simulator's 19 closed-loop
//              values; controls (heading command, depth command) at the planning speed.
//
// Both spaces lead with R^3 (position, the bounds) then SO2 (yaw), so the goal, the
// validity check and the projection are shared.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <ompl/base/StateSpace.h>
#include <ompl/control/ControlSpace.h>
#include <ompl/control/PathControl.h>

#include "problem.hpp"

namespace peer {

namespace ob = ompl::base;
namespace oc = ompl::control;

class Model {
public:
    virtual ~Model() = default;
    virtual std::string name() const = 0;
    // Propagation step (s) and the shortest and longest control, in steps.
    virtual double step() const = 0;
    virtual unsigned min_steps() const = 0;
    virtual unsigned max_steps() const = 0;
    virtual ob::StateSpacePtr space() const = 0;
    virtual oc::ControlSpacePtr controls(const ob::StateSpacePtr& space) const = 0;
    virtual void propagate(const ob::State* from, const oc::Control* control, double duration,
                           ob::State* to) const = 0;
    // Pitch within its limit (the bounds and obstacles are the World's).
    virtual bool within_limits(const ob::State* state) const = 0;
    virtual void set_start(ob::State* state) const = 0;
    // Names of the output columns and the path's samples, replayed at the model's
    // output step (the closed-loop model: every simulator step).
    virtual std::vector<std::string> columns() const = 0;
    virtual double output_step() const = 0;
    virtual std::vector<std::vector<double>> samples(const oc::PathControl& path) const = 0;

    // Position (m) of a state of either space (its first subspace).
    static std::array<double, 3> position(const ob::State* state);
};

// `name` is "kinematic" or "closed-loop"; throws std::runtime_error on anything else or
// when the closed-loop step library cannot be loaded.
std::unique_ptr<Model> make_model(const std::string& name, const Problem& problem);

}  // namespace peer
