// The project's closed-loop 6-DOF vehicle as an OMPL model (see models.hpp).
//
// The step is the CasADi function rksp.dynamics.simulator builds (autopilot, actuators,
// RK4 of the 6-DOF model), compiled to C by rksp.dynamics.compiled and loaded here with
// dlopen: inputs s (19) and reference [psi_cmd, z_cmd, u_cmd]; outputs s_next (19) and
// the applied controls (3).  A control is held for a whole number of propagation steps
// of STEP s, each STEP / dt simulator steps.
#include <dlfcn.h>

#include <cmath>
#include <stdexcept>

#include <ompl/control/spaces/RealVectorControlSpace.h>

#include "models.hpp"
#include "spaces.hpp"

namespace peer {
namespace {

using casadi_int = long long int;  // CasADi's default in generated code
using StepFn = int (*)(const double**, double**, casadi_int*, double*, int);
using WorkFn = int (*)(casadi_int*, casadi_int*, casadi_int*, casadi_int*);
using SparsityFn = const casadi_int* (*)(casadi_int);

constexpr int NS = 19;             // closed-loop state: vehicle 12, actuators 3, integrators 4
constexpr int YAW = 5, PITCH = 4;  // indices in the vehicle state
constexpr double STEP = 0.5;       // s per propagation step
// rest subspace: the 19 values less x, y, z and yaw, in order
constexpr int REST[15] = {3, 4, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18};

class CompiledStep {
public:
    CompiledStep(const std::string& library, const std::string& function) {
        handle_ = dlopen(library.c_str(), RTLD_NOW | RTLD_LOCAL);
        if (handle_ == nullptr) throw std::runtime_error("dlopen " + library + ": " + dlerror());
        step_ = reinterpret_cast<StepFn>(dlsym(handle_, function.c_str()));
        auto work = reinterpret_cast<WorkFn>(dlsym(handle_, (function + "_work").c_str()));
        auto sparsity_in = reinterpret_cast<SparsityFn>(dlsym(handle_, (function + "_sparsity_in").c_str()));
        if (step_ == nullptr || work == nullptr || sparsity_in == nullptr) {
            throw std::runtime_error(library + ": no CasADi function '" + function + "'");
        }
        casadi_int sz_arg = 0, sz_res = 0, sz_iw = 0, sz_w = 0;
        work(&sz_arg, &sz_res, &sz_iw, &sz_w);
        if (sparsity_in(0)[0] != NS || sparsity_in(1)[0] != 3) {
            throw std::runtime_error(function + ": expected inputs s (19) and reference (3)");
        }
        arg_.resize(static_cast<std::size_t>(std::max<casadi_int>(sz_arg, 2)));
        res_.resize(static_cast<std::size_t>(std::max<casadi_int>(sz_res, 2)));
        iw_.resize(static_cast<std::size_t>(std::max<casadi_int>(sz_iw, 1)));
        w_.resize(static_cast<std::size_t>(std::max<casadi_int>(sz_w, 1)));
    }

    // One simulator step from s under reference ref; s is overwritten with the next state.
    void operator()(double* s, const double* ref) const {
        double next[NS], applied[3];
        arg_[0] = s;
        arg_[1] = ref;
        res_[0] = next;
        res_[1] = applied;
        if (step_(arg_.data(), res_.data(), iw_.data(), w_.data(), 0) != 0) {
            throw std::runtime_error("the closed-loop step failed");
        }
        std::copy(next, next + NS, s);
    }

private:
    void* handle_ = nullptr;
    StepFn step_ = nullptr;
    mutable std::vector<const double*> arg_;
    mutable std::vector<double*> res_;
    mutable std::vector<casadi_int> iw_;
    mutable std::vector<double> w_;
};

class ClosedLoopModel : public Model {
public:
    explicit ClosedLoopModel(const Problem& problem)
        : p_(problem), step_fn_(problem.step_library, problem.step_function),
          inner_(static_cast<int>(std::lround(STEP / problem.step_dt))) {
        if (problem.start_closed_loop.size() != NS) {
            throw std::runtime_error("the closed-loop model needs the record start_closed_loop");
        }
        if (std::abs(inner_ * problem.step_dt - STEP) > 1e-9) {
            throw std::runtime_error("the step library's dt must divide 0.5 s");
        }
    }

    std::string name() const override { return "closed-loop"; }
    double step() const override { return STEP; }
    unsigned min_steps() const override { return 4; }
    unsigned max_steps() const override { return 60; }

    ob::StateSpacePtr space() const override {
        auto space = std::make_shared<ob::CompoundStateSpace>();
        space->addSubspace(position_space(p_.bounds_min.data(), p_.bounds_max.data()), 1.0);
        space->addSubspace(std::make_shared<ob::SO2StateSpace>(), YAW_WEIGHT);
        auto rest = std::make_shared<ob::RealVectorStateSpace>(15);
        rest->setBounds(-1000.0, 1000.0);  // sampled only as targets; no weight in the distance
        space->addSubspace(rest, 0.0);
        space->lock();
        return space;
    }

    oc::ControlSpacePtr controls(const ob::StateSpacePtr& space) const override {
        auto controls = std::make_shared<oc::RealVectorControlSpace>(space, 2);
        ob::RealVectorBounds bounds(2);
        bounds.setLow(0, -M_PI);
        bounds.setHigh(0, M_PI);
        bounds.setLow(1, p_.bounds_min[2] + p_.depth_margin);
        bounds.setHigh(1, std::max(p_.bounds_min[2] + p_.depth_margin,
                                   p_.bounds_max[2] - p_.depth_margin));
        controls->setBounds(bounds);
        return controls;
    }

    void propagate(const ob::State* from, const oc::Control* control, double duration,
                   ob::State* to) const override {
        double s[NS];
        unpack(from, s);
        const double* u = control->as<oc::RealVectorControlSpace::ControlType>()->values;
        const double ref[3] = {u[0], u[1], p_.speed};
        int steps = static_cast<int>(std::lround(duration / p_.step_dt));
        for (int k = 0; k < steps; ++k) step_fn_(s, ref);
        pack(s, to);
    }

    bool within_limits(const ob::State* state) const override {
        return std::abs(vector_part(state, 2)[1]) <= p_.pitch_max;  // REST[1] is pitch
    }

    void set_start(ob::State* state) const override { pack(p_.start_closed_loop.data(), state); }

    std::vector<std::string> columns() const override {
        return {"x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r",
                "rudder", "elevator", "thrust"};
    }

    double output_step() const override { return p_.step_dt; }

    std::vector<std::vector<double>> samples(const oc::PathControl& path) const override {
        double s[NS];
        std::copy(p_.start_closed_loop.begin(), p_.start_closed_loop.end(), s);
        std::vector<std::vector<double>> rows{std::vector<double>(s, s + 15)};
        for (std::size_t i = 0; i < path.getControlCount(); ++i) {
            const double* u = path.getControl(i)->as<oc::RealVectorControlSpace::ControlType>()->values;
            const double ref[3] = {u[0], u[1], p_.speed};
            int steps = static_cast<int>(std::lround(path.getControlDuration(i) / p_.step_dt));
            for (int k = 0; k < steps; ++k) {
                step_fn_(s, ref);
                rows.emplace_back(s, s + 15);
            }
        }
        return rows;
    }

private:
    const Problem& p_;
    CompiledStep step_fn_;
    int inner_;

    static void unpack(const ob::State* state, double* s) {
        const double* xyz = vector_part(state, 0);
        const double* rest = vector_part(state, 2);
        s[0] = xyz[0];
        s[1] = xyz[1];
        s[2] = xyz[2];
        s[YAW] = yaw_of(state);
        for (int i = 0; i < 15; ++i) s[REST[i]] = rest[i];
    }

    static void pack(const double* s, ob::State* state) {
        double* xyz = vector_part(state, 0);
        double* rest = vector_part(state, 2);
        xyz[0] = s[0];
        xyz[1] = s[1];
        xyz[2] = s[2];
        yaw_of(state) = std::atan2(std::sin(s[YAW]), std::cos(s[YAW]));
        for (int i = 0; i < 15; ++i) rest[i] = s[REST[i]];
    }
};

}  // namespace

std::unique_ptr<Model> make_closed_loop(const Problem& problem) {
    return std::make_unique<ClosedLoopModel>(problem);
}

}  // namespace peer
