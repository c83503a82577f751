// Assembling an OMPL control problem: goal ball, projection, validity, planners.
#pragma once

#include <memory>
#include <string>

#include <ompl/base/Planner.h>
#include <ompl/control/SimpleSetup.h>

#include "models.hpp"
#include "world.hpp"

namespace peer {

// The control setup of `model` in `world`: the start, the goal ball, the validity check
// (pitch within its limit, position free), the propagation step and control durations,
// and a default projection onto the position (cells of 20 x 20 x 10 m) for the
// planners that need one (KPIECE1, EST, PDST).
std::shared_ptr<oc::SimpleSetup> make_setup(const Model& model, const World& world,
                                            const Problem& problem);

// One of SST, RRT, KPIECE1, EST, PDST with OMPL's default settings; throws
// std::runtime_error naming the known planners otherwise.
ob::PlannerPtr make_planner(const std::string& name, const oc::SpaceInformationPtr& si);

}  // namespace peer
