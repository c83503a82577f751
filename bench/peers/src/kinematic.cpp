// The reduced kinematic AUV model (see models.hpp).
#include <algorithm>
#include <cmath>

#include <ompl/control/spaces/RealVectorControlSpace.h>

#include "models.hpp"
#include "spaces.hpp"

namespace peer {
namespace {

constexpr double STEP = 0.5;       // s per propagation step
constexpr double SUBSTEP = 0.25;   // s, longest RK4 sub-step

struct Pose {
    double x, y, z, yaw, pitch;
};

Pose rate(const Pose& p, double speed, double r, double q) {
    double c = std::cos(p.pitch);
    return {speed * c * std::cos(p.yaw), speed * c * std::sin(p.yaw), -speed * std::sin(p.pitch),
            r, q};
}

Pose add(const Pose& p, const Pose& d, double h) {
    return {p.x + h * d.x, p.y + h * d.y, p.z + h * d.z, p.yaw + h * d.yaw, p.pitch + h * d.pitch};
}

class KinematicModel : public Model {
public:
    explicit KinematicModel(const Problem& problem) : p_(problem) {}

    std::string name() const override { return "kinematic"; }
    double step() const override { return STEP; }
    unsigned min_steps() const override { return 1; }
    unsigned max_steps() const override { return 20; }

    ob::StateSpacePtr space() const override {
        auto space = std::make_shared<ob::CompoundStateSpace>();
        space->addSubspace(position_space(p_.bounds_min.data(), p_.bounds_max.data()), 1.0);
        space->addSubspace(std::make_shared<ob::SO2StateSpace>(), YAW_WEIGHT);
        auto pitch = std::make_shared<ob::RealVectorStateSpace>(1);
        pitch->setBounds(-p_.pitch_max, p_.pitch_max);
        space->addSubspace(pitch, YAW_WEIGHT);
        space->lock();
        return space;
    }

    oc::ControlSpacePtr controls(const ob::StateSpacePtr& space) const override {
        auto controls = std::make_shared<oc::RealVectorControlSpace>(space, 2);
        ob::RealVectorBounds bounds(2);
        bounds.setLow(0, -p_.yaw_rate_max);
        bounds.setHigh(0, p_.yaw_rate_max);
        bounds.setLow(1, -p_.pitch_rate_max);
        bounds.setHigh(1, p_.pitch_rate_max);
        controls->setBounds(bounds);
        return controls;
    }

    void propagate(const ob::State* from, const oc::Control* control, double duration,
                   ob::State* to) const override {
        const double* u = control->as<oc::RealVectorControlSpace::ControlType>()->values;
        const double* xyz = vector_part(from, 0);
        Pose p{xyz[0], xyz[1], xyz[2], yaw_of(from), vector_part(from, 2)[0]};
        int n = std::max(1, static_cast<int>(std::ceil(duration / SUBSTEP - 1e-9)));
        double h = duration / n;
        for (int k = 0; k < n; ++k) {
            Pose k1 = rate(p, p_.speed, u[0], u[1]);
            Pose k2 = rate(add(p, k1, h / 2), p_.speed, u[0], u[1]);
            Pose k3 = rate(add(p, k2, h / 2), p_.speed, u[0], u[1]);
            Pose k4 = rate(add(p, k3, h), p_.speed, u[0], u[1]);
            p = {p.x + h / 6 * (k1.x + 2 * k2.x + 2 * k3.x + k4.x),
                 p.y + h / 6 * (k1.y + 2 * k2.y + 2 * k3.y + k4.y),
                 p.z + h / 6 * (k1.z + 2 * k2.z + 2 * k3.z + k4.z),
                 p.yaw + h * u[0], p.pitch + h * u[1]};
            p.pitch = std::clamp(p.pitch, -p_.pitch_max, p_.pitch_max);  // saturates
        }
        double* out = vector_part(to, 0);
        out[0] = p.x;
        out[1] = p.y;
        out[2] = p.z;
        yaw_of(to) = std::atan2(std::sin(p.yaw), std::cos(p.yaw));
        vector_part(to, 2)[0] = p.pitch;
    }

    bool within_limits(const ob::State* state) const override {
        return std::abs(vector_part(state, 2)[0]) <= p_.pitch_max + 1e-12;
    }

    void set_start(ob::State* state) const override {
        double* xyz = vector_part(state, 0);
        for (int i = 0; i < 3; ++i) xyz[i] = p_.start[static_cast<std::size_t>(i)];
        yaw_of(state) = p_.start_yaw;
        vector_part(state, 2)[0] = p_.start_pitch;
    }

    std::vector<std::string> columns() const override {
        return {"x", "y", "z", "yaw", "pitch"};
    }

    double output_step() const override { return STEP; }

    std::vector<std::vector<double>> samples(const oc::PathControl& path) const override {
        oc::PathControl dense(path);
        dense.interpolate();
        std::vector<std::vector<double>> rows;
        for (std::size_t i = 0; i < dense.getStateCount(); ++i) {
            const ob::State* s = dense.getState(i);
            const double* xyz = vector_part(s, 0);
            rows.push_back({xyz[0], xyz[1], xyz[2], yaw_of(s), vector_part(s, 2)[0]});
        }
        return rows;
    }

private:
    const Problem& p_;
};

}  // namespace

std::unique_ptr<Model> make_kinematic(const Problem& problem) {
    return std::make_unique<KinematicModel>(problem);
}

}  // namespace peer
