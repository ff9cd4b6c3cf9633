// Loads on structures: ramp and follower loads (structural_loads.hpp).
#include "tbbm/structural_loads.hpp"

#include <algorithm>

namespace tbbm {

double rampFactor(double time, double ramp) noexcept {
    if (!(ramp > 0.0)) return 1.0;
    return std::min(1.0, std::max(0.0, time / ramp));
}

void addFollowerLineLoad(const double* x, const std::int32_t* segments, std::size_t n_segments, double q,
                         const double axis[3], double* force) noexcept {
    for (std::size_t s = 0; s < n_segments; ++s) {
        const std::size_t i = std::size_t(segments[2 * s]), j = std::size_t(segments[2 * s + 1]);
        const double d[3] = {x[3 * j] - x[3 * i], x[3 * j + 1] - x[3 * i + 1], x[3 * j + 2] - x[3 * i + 2]};
        // q |d| along axis x d / |d|, shared by the two ends
        const double h = 0.5 * q;
        const double f[3] = {h * (axis[1] * d[2] - axis[2] * d[1]), h * (axis[2] * d[0] - axis[0] * d[2]),
                             h * (axis[0] * d[1] - axis[1] * d[0])};
        for (int c = 0; c < 3; ++c) {
            force[3 * i + std::size_t(c)] += f[c];
            force[3 * j + std::size_t(c)] += f[c];
        }
    }
}

void addFollowerPressure(const double* x, const std::int32_t* triangles, std::size_t n_triangles, double p,
                         double* force) noexcept {
    for (std::size_t t = 0; t < n_triangles; ++t) {
        const std::size_t a = std::size_t(triangles[3 * t]), b = std::size_t(triangles[3 * t + 1]),
                          c = std::size_t(triangles[3 * t + 2]);
        const double u[3] = {x[3 * b] - x[3 * a], x[3 * b + 1] - x[3 * a + 1], x[3 * b + 2] - x[3 * a + 2]};
        const double v[3] = {x[3 * c] - x[3 * a], x[3 * c + 1] - x[3 * a + 1], x[3 * c + 2] - x[3 * a + 2]};
        // p times the area vector u x v / 2, a third to each node
        const double s = p / 6.0;
        const double f[3] = {s * (u[1] * v[2] - u[2] * v[1]), s * (u[2] * v[0] - u[0] * v[2]),
                             s * (u[0] * v[1] - u[1] * v[0])};
        for (const std::size_t n : {a, b, c})
            for (int k = 0; k < 3; ++k) force[3 * n + std::size_t(k)] += f[k];
    }
}

}  // namespace tbbm
