// The model factory and the shared position accessor (see models.hpp).
#include "models.hpp"

#include <stdexcept>

#include "spaces.hpp"

namespace peer {

std::unique_ptr<Model> make_kinematic(const Problem& problem);
std::unique_ptr<Model> make_closed_loop(const Problem& problem);

std::array<double, 3> Model::position(const ob::State* state) {
    const double* xyz = vector_part(state, 0);
    return {xyz[0], xyz[1], xyz[2]};
}

std::unique_ptr<Model> make_model(const std::string& name, const Problem& problem) {
    if (name == "kinematic") return make_kinematic(problem);
    if (name == "closed-loop") {
        if (problem.step_library.empty()) {
            throw std::runtime_error("the closed-loop model needs the record step_library");
        }
        return make_closed_loop(problem);
    }
    throw std::runtime_error("--model must be kinematic or closed-loop, got '" + name + "'");
}

}  // namespace peer
