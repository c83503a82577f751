// rksp_ompl_peer: one run of one of OMPL's control planners on a problem the harness wrote.
//
//   rksp_ompl_peer --problem FILE --planner SST|RRT|KPIECE1|EST|PDST
//                  --model kinematic|closed-loop --budget SECONDS --seed N
//
// Prints one JSON object on stdout: {"solved", "exact", "planner", "model", "seed",
// "ompl_seed", "ompl_version", "budget_s", "time_s" (wall time of solve, s), "vertices"
// (the planner's tree), "distance_to_goal_m", "margin_m", "dt" (s between samples),
// "columns", "states" (the solution replayed at dt, exact solutions only)}.  The
// planner stops at its first exact solution or at the budget.  OMPL's seed is N + 1
// (OMPL refuses 0).  Bad arguments or a bad problem file: a message on stderr, exit 2.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <map>
#include <string>

#include <ompl/base/PlannerData.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include "models.hpp"
#include "problem.hpp"
#include "setup.hpp"
#include "world.hpp"

#ifndef RKSP_OMPL_VERSION
#define RKSP_OMPL_VERSION "unknown"
#endif

namespace {

// OMPL's messages go to stderr: stdout carries only the JSON result.
class StderrHandler : public ompl::msg::OutputHandler {
public:
    void log(const std::string& text, ompl::msg::LogLevel level, const char*, int) override {
        if (level >= ompl::msg::LOG_WARN) std::fprintf(stderr, "ompl: %s\n", text.c_str());
    }
};

std::map<std::string, std::string> arguments(int argc, char** argv) {
    std::map<std::string, std::string> args;
    for (int i = 1; i < argc; i += 2) {
        std::string key = argv[i];
        if (key.rfind("--", 0) != 0 || i + 1 >= argc) {
            throw std::runtime_error("expected --name value pairs, got '" + key + "'");
        }
        args[key.substr(2)] = argv[i + 1];
    }
    for (const char* needed : {"problem", "planner", "model", "budget", "seed"}) {
        if (!args.count(needed)) throw std::runtime_error(std::string("missing --") + needed);
    }
    return args;
}

void print_number(double value) {
    if (std::isfinite(value)) {
        std::printf("%.10g", value);
    } else {
        std::printf("null");
    }
}

void print_result(const std::map<std::string, std::string>& args, const peer::Model& model,
                  bool exact, double seconds, unsigned vertices, double distance, double margin,
                  const std::vector<std::vector<double>>& rows) {
    std::printf("{\"solved\": %s, \"exact\": %s, \"planner\": \"%s\", \"model\": \"%s\"",
                exact ? "true" : "false", exact ? "true" : "false", args.at("planner").c_str(),
                model.name().c_str());
    std::printf(", \"seed\": %s, \"ompl_seed\": %lu, \"ompl_version\": \"%s\", \"budget_s\": %s",
                args.at("seed").c_str(), std::stoul(args.at("seed")) + 1, RKSP_OMPL_VERSION,
                args.at("budget").c_str());
    std::printf(", \"time_s\": %.6f, \"vertices\": %u, \"distance_to_goal_m\": ", seconds, vertices);
    print_number(distance);
    std::printf(", \"margin_m\": %.6f, \"dt\": %.6f, \"columns\": [", margin, model.output_step());
    auto names = model.columns();
    for (std::size_t i = 0; i < names.size(); ++i) {
        std::printf("%s\"%s\"", i ? ", " : "", names[i].c_str());
    }
    std::printf("], \"states\": [");
    for (std::size_t r = 0; r < rows.size(); ++r) {
        std::printf(r ? ", [" : "[");
        for (std::size_t c = 0; c < rows[r].size(); ++c) {
            if (c) std::printf(", ");
            print_number(rows[r][c]);
        }
        std::printf("]");
    }
    std::printf("]}\n");
}

int run(const std::map<std::string, std::string>& args) {
    double budget = std::stod(args.at("budget"));
    unsigned long seed = std::stoul(args.at("seed"));
    if (!(budget > 0.0)) throw std::runtime_error("--budget must be positive");
    ompl::RNG::setSeed(static_cast<std::uint_fast32_t>(seed + 1));
    peer::Problem problem = peer::read_problem(args.at("problem"));
    auto model = peer::make_model(args.at("model"), problem);
    // half the distance flown over one propagation step (see world.hpp)
    double margin = 0.5 * problem.speed * model->step() + 0.01;
    peer::World world(problem, margin);
    auto setup = peer::make_setup(*model, world, problem);
    setup->setPlanner(peer::make_planner(args.at("planner"), setup->getSpaceInformation()));
    // any solution satisfies the objective: SST, which optimises, stops at its first one
    auto objective = std::make_shared<ompl::base::PathLengthOptimizationObjective>(
        setup->getSpaceInformation());
    objective->setCostThreshold(ompl::base::Cost(std::numeric_limits<double>::infinity()));
    setup->setOptimizationObjective(objective);
    setup->setup();
    auto pdef = setup->getProblemDefinition();
    auto stop = ompl::base::plannerOrTerminationCondition(
        ompl::base::timedPlannerTerminationCondition(budget),
        ompl::base::exactSolnPlannerTerminationCondition(pdef));
    auto started = std::chrono::steady_clock::now();
    setup->solve(stop);
    double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    bool exact = pdef->hasExactSolution();
    ompl::base::PlannerData data(setup->getSpaceInformation());
    setup->getPlanner()->getPlannerData(data);
    double distance = pdef->hasSolution() ? pdef->getSolutionDifference() : -1.0;
    std::vector<std::vector<double>> rows;
    if (exact) {
        rows = model->samples(setup->getSolutionPath());
        distance = 0.0;
    }
    print_result(args, *model, exact, seconds, data.numVertices(),
                 distance < 0.0 ? std::nan("") : distance, margin, rows);
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    StderrHandler handler;
    ompl::msg::useOutputHandler(&handler);
    ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
    try {
        return run(arguments(argc, argv));
    } catch (const std::exception& error) {
        std::fprintf(stderr, "rksp_ompl_peer: %s\n", error.what());
        return 2;
    }
}
