// The free space of a problem: bounds and obstacles, with an xy grid index.
//
// A point is free when it is inside the bounds and at least `reach` metres from every
// obstacle surface, where reach = clearance + margin.  The planners check states a
// propagation step apart; with margin = half the distance flown over one step, two
// free states imply the straight segment between them keeps the clearance (a distance
// is 1-Lipschitz).  The harness judges every path again with the project's own
// flyability check (exact FCL distances and swept capsules), so this check only guides.
#pragma once

#include <array>
#include <vector>

#include "problem.hpp"

namespace peer {

// Signed distance (m) from `p` to the surface of `o`: negative inside.
double surface_distance(const Obstacle& o, const std::array<double, 3>& p);

class World {
public:
    World(const Problem& problem, double margin, double cell = 25.0);

    // Inside the bounds and `reach` clear of every obstacle.
    bool free(const std::array<double, 3>& p) const;

    // Inside the bounds (no obstacle test).
    bool in_bounds(const std::array<double, 3>& p) const;

    double reach() const { return reach_; }

private:
    const Problem& problem_;
    double reach_;
    double cell_;
    int nx_ = 1, ny_ = 1;
    std::vector<std::vector<int>> buckets_;  // obstacle indices per xy cell

    int column(double x) const;
    int row(double y) const;
};

}  // namespace peer
