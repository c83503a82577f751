// Accessors shared by the models: R^3 position first, SO2 yaw second, then the rest.
#pragma once

#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/base/spaces/SO2StateSpace.h>
#include <ompl/base/StateSpaceTypes.h>
#include <ompl/base/State.h>

namespace peer {

namespace ob = ompl::base;

inline double* vector_part(ob::State* state, unsigned index) {
    return state->as<ob::CompoundState>()->as<ob::RealVectorStateSpace::StateType>(index)->values;
}

inline const double* vector_part(const ob::State* state, unsigned index) {
    return state->as<ob::CompoundState>()->as<ob::RealVectorStateSpace::StateType>(index)->values;
}

inline double& yaw_of(ob::State* state) {
    return state->as<ob::CompoundState>()->as<ob::SO2StateSpace::StateType>(1)->value;
}

inline double yaw_of(const ob::State* state) {
    return state->as<ob::CompoundState>()->as<ob::SO2StateSpace::StateType>(1)->value;
}

// The R^3 position subspace bounded by the problem's bounds.
inline std::shared_ptr<ob::RealVectorStateSpace> position_space(const double* low,
                                                                const double* high) {
    auto space = std::make_shared<ob::RealVectorStateSpace>(3);
    ob::RealVectorBounds bounds(3);
    for (int i = 0; i < 3; ++i) {
        bounds.setLow(i, low[i]);
        bounds.setHigh(i, high[i]);
    }
    space->setBounds(bounds);
    return space;
}

// metres of distance per radian of yaw (RKP's heading weight)
constexpr double YAW_WEIGHT = 10.0;

}  // namespace peer
