// Loads on structures (docs/structures.md): the time ramp of every structural load and the follower
// loads that turn with the structure, recomputed by the host every step from the current positions
// (where it adds its other applied loads, before damping). Host-independent: positions and forces
// are flat arrays, 3 doubles per node, indexed as the host packed them. SI units.
#pragma once

#include <cstddef>
#include <cstdint>

namespace tbbm {

// Fraction [-] of a load's value at `time` [s]: time / ramp up to ramp [s], then 1; ramp <= 0: 1.
double rampFactor(double time, double ramp) noexcept;

// Adds the nodal forces [N] of a follower line load q [N/m] on a planar chain or ring: on segment
// d = x_j - x_i (segments[2s], segments[2s+1]: node indices) the force q (axis x d) acts along the
// current normal of the segment, half on each end; axis: unit normal of the member's plane.
void addFollowerLineLoad(const double* positions, const std::int32_t* segments, std::size_t n_segments, double q,
                         const double axis[3], double* force) noexcept;

// Adds the nodal forces [N] of a follower pressure p [Pa] on a triangulated surface: triangle
// (a, b, c) (triangles[3t ...]) carries p (x_b - x_a) x (x_c - x_a) / 2, its current area along its
// current right-handed normal, a third on each node (the consistent load of a linear triangle).
void addFollowerPressure(const double* positions, const std::int32_t* triangles, std::size_t n_triangles, double p,
                         double* force) noexcept;

}  // namespace tbbm
