// Obstacle distances and the grid index (see world.hpp).
#include "world.hpp"

#include <algorithm>
#include <cmath>

namespace peer {

double surface_distance(const Obstacle& o, const std::array<double, 3>& p) {
    double dx = p[0] - o.center[0], dy = p[1] - o.center[1], dz = p[2] - o.center[2];
    switch (o.shape) {
        case Shape::Sphere:
            return std::sqrt(dx * dx + dy * dy + dz * dz) - o.radius;
        case Shape::Cylinder: {
            double radial = std::hypot(dx, dy) - o.radius;
            double axial = std::abs(dz) - 0.5 * o.size[2];
            if (radial <= 0.0 && axial <= 0.0) return std::max(radial, axial);
            return std::hypot(std::max(radial, 0.0), std::max(axial, 0.0));
        }
        case Shape::Box: {
            double c = std::cos(o.yaw), s = std::sin(o.yaw);
            // into the box frame: rotate by -yaw about the vertical
            double q[3] = {c * dx + s * dy, -s * dx + c * dy, dz};
            double outside = 0.0, inside = -1e300;
            for (int i = 0; i < 3; ++i) {
                double d = std::abs(q[i]) - 0.5 * o.size[i];
                outside += std::max(d, 0.0) * std::max(d, 0.0);
                inside = std::max(inside, d);
            }
            return outside > 0.0 ? std::sqrt(outside) : inside;
        }
    }
    return 0.0;
}

namespace {

// Half extents of an obstacle's axis-aligned box in x and y (m).
std::array<double, 2> half_extents(const Obstacle& o) {
    if (o.shape != Shape::Box) return {o.radius, o.radius};
    double c = std::abs(std::cos(o.yaw)), s = std::abs(std::sin(o.yaw));
    return {0.5 * (c * o.size[0] + s * o.size[1]), 0.5 * (s * o.size[0] + c * o.size[1])};
}

}  // namespace

World::World(const Problem& problem, double margin, double cell)
    : problem_(problem), reach_(problem.clearance + margin), cell_(cell) {
    nx_ = std::max(1, static_cast<int>(std::ceil((problem.bounds_max[0] - problem.bounds_min[0]) / cell)));
    ny_ = std::max(1, static_cast<int>(std::ceil((problem.bounds_max[1] - problem.bounds_min[1]) / cell)));
    buckets_.assign(static_cast<std::size_t>(nx_) * ny_, {});
    for (std::size_t k = 0; k < problem.obstacles.size(); ++k) {
        const Obstacle& o = problem.obstacles[k];
        auto half = half_extents(o);
        double zlow = o.center[2] - (o.shape == Shape::Box ? 0.5 * o.size[2]
                                     : o.shape == Shape::Cylinder ? 0.5 * o.size[2] : o.radius);
        double zhigh = 2.0 * o.center[2] - zlow;
        if (zhigh < problem.bounds_min[2] - reach_ || zlow > problem.bounds_max[2] + reach_) continue;
        int i0 = column(o.center[0] - half[0] - reach_), i1 = column(o.center[0] + half[0] + reach_);
        int j0 = row(o.center[1] - half[1] - reach_), j1 = row(o.center[1] + half[1] + reach_);
        for (int i = i0; i <= i1; ++i) {
            for (int j = j0; j <= j1; ++j) buckets_[static_cast<std::size_t>(i) * ny_ + j].push_back(static_cast<int>(k));
        }
    }
}

int World::column(double x) const {
    int i = static_cast<int>(std::floor((x - problem_.bounds_min[0]) / cell_));
    return std::clamp(i, 0, nx_ - 1);
}

int World::row(double y) const {
    int j = static_cast<int>(std::floor((y - problem_.bounds_min[1]) / cell_));
    return std::clamp(j, 0, ny_ - 1);
}

bool World::in_bounds(const std::array<double, 3>& p) const {
    for (int i = 0; i < 3; ++i) {
        if (!(p[i] >= problem_.bounds_min[i] && p[i] <= problem_.bounds_max[i])) return false;
    }
    return true;
}

bool World::free(const std::array<double, 3>& p) const {
    if (!in_bounds(p)) return false;
    const auto& bucket = buckets_[static_cast<std::size_t>(column(p[0])) * ny_ + row(p[1])];
    for (int k : bucket) {
        if (surface_distance(problem_.obstacles[static_cast<std::size_t>(k)], p) < reach_) return false;
    }
    return true;
}

}  // namespace peer
