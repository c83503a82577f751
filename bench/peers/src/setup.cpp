// Assembling the OMPL control problem (see setup.hpp).
#include "setup.hpp"

#include <limits>

#include <cmath>
#include <stdexcept>

#include <ompl/base/ProjectionEvaluator.h>
#include <ompl/base/goals/GoalSampleableRegion.h>
#include <ompl/control/planners/est/EST.h>
#include <ompl/control/planners/kpiece/KPIECE1.h>
#include <ompl/control/planners/pdst/PDST.h>
#include <ompl/control/planners/rrt/RRT.h>
#include <ompl/control/planners/sst/SST.h>
#include <ompl/util/RandomNumbers.h>

#include "spaces.hpp"

namespace peer {
namespace {

// The goal ball: a state is in it when its position is within the radius of the centre;
// goal samples put a random state's position at a random point of the ball.
class BallGoal : public ob::GoalSampleableRegion {
public:
    BallGoal(const ob::SpaceInformationPtr& si, const Problem& problem)
        : ob::GoalSampleableRegion(si), center_(problem.goal), radius_(problem.goal_radius),
          sampler_(si->allocStateSampler()) {
        setThreshold(radius_);
    }

    double distanceGoal(const ob::State* state) const override {
        auto p = Model::position(state);
        return std::sqrt(std::pow(p[0] - center_[0], 2) + std::pow(p[1] - center_[1], 2) +
                         std::pow(p[2] - center_[2], 2));
    }

    void sampleGoal(ob::State* state) const override {
        sampler_->sampleUniform(state);
        double* xyz = vector_part(state, 0);
        double offset[3];
        do {
            for (double& o : offset) o = rng_.uniformReal(-radius_, radius_);
        } while (offset[0] * offset[0] + offset[1] * offset[1] + offset[2] * offset[2] >
                 radius_ * radius_);
        for (int i = 0; i < 3; ++i) xyz[i] = center_[static_cast<std::size_t>(i)] + offset[i];
    }

    unsigned int maxSampleCount() const override { return std::numeric_limits<unsigned>::max(); }

private:
    std::array<double, 3> center_;
    double radius_;
    ob::StateSamplerPtr sampler_;
    mutable ompl::RNG rng_;
};

// Position cells of 20 x 20 x 10 m: the projection KPIECE1, EST and PDST grow by.
class PositionProjection : public ob::ProjectionEvaluator {
public:
    explicit PositionProjection(const ob::StateSpace* space) : ob::ProjectionEvaluator(space) {}

    unsigned int getDimension() const override { return 3; }

    void defaultCellSizes() override { cellSizes_ = {20.0, 20.0, 10.0}; }

    void project(const ob::State* state, Eigen::Ref<Eigen::VectorXd> projection) const override {
        auto p = Model::position(state);
        projection << p[0], p[1], p[2];
    }
};

}  // namespace

std::shared_ptr<oc::SimpleSetup> make_setup(const Model& model, const World& world,
                                            const Problem& problem) {
    auto space = model.space();
    space->registerDefaultProjection(std::make_shared<PositionProjection>(space.get()));
    auto setup = std::make_shared<oc::SimpleSetup>(model.controls(space));
    auto si = setup->getSpaceInformation();
    setup->setStateValidityChecker([&model, &world](const ob::State* state) {
        return model.within_limits(state) && world.free(Model::position(state));
    });
    setup->setStatePropagator([&model](const ob::State* from, const oc::Control* control,
                                       double duration, ob::State* to) {
        model.propagate(from, control, duration, to);
    });
    si->setPropagationStepSize(model.step());
    si->setMinMaxControlDuration(model.min_steps(), model.max_steps());
    ob::ScopedState<> start(space);
    model.set_start(start.get());
    setup->setStartState(start);
    setup->setGoal(std::make_shared<BallGoal>(si, problem));
    return setup;
}

ob::PlannerPtr make_planner(const std::string& name, const oc::SpaceInformationPtr& si) {
    if (name == "SST") return std::make_shared<oc::SST>(si);
    if (name == "RRT") return std::make_shared<oc::RRT>(si);
    if (name == "KPIECE1") return std::make_shared<oc::KPIECE1>(si);
    if (name == "EST") return std::make_shared<oc::EST>(si);
    if (name == "PDST") return std::make_shared<oc::PDST>(si);
    throw std::runtime_error("--planner must be one of SST, RRT, KPIECE1, EST, PDST, got '" +
                             name + "'");
}

}  // namespace peer
