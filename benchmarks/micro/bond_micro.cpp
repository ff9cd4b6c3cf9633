// Micro benchmark of the core's hot path: tbbm::TimoshenkoBeamBond::calculateForce on N bonds
// (random geometry near touching equal spheres, small random velocities), M sweeps.
// Prints ns per call. Build: see benchmarks/Makefile (links ../core/build/libtbbm_core.a).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "tbbm/tbbm.hpp"

int main(int argc, char** argv) {
    const int N = argc > 1 ? std::atoi(argv[1]) : 134145;
    const int M = argc > 2 ? std::atoi(argv[2]) : 50;
    tbbm::BondParameters p{};
    p.young = 40e9;
    p.poisson = 0.2;
    p.contact_radius_multiplier = 1.1;
    tbbm::TimoshenkoBeamBond model;
    model.setup(p);
    model.starting();
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> u(-1, 1);
    const double r = 2.2e-3, dt = 3.2e-8;
    std::vector<tbbm::ElementData> A(N), B(N);
    std::vector<double> props(size_t(N) * tbbm::TimoshenkoBeamBond::propertySize());
    for (int k = 0; k < N; ++k) {
        A[k].id = 2 * k; B[k].id = 2 * k + 1;
        A[k].radius = B[k].radius = r;
        double d[3] = {u(rng), u(rng), u(rng)}, n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        for (int c = 0; c < 3; ++c) {
            A[k].position[c] = 0.01 * u(rng);
            B[k].position[c] = A[k].position[c] + 2 * r * d[c] / n;
            A[k].velocity[c] = 0.01 * u(rng); B[k].velocity[c] = 0.01 * u(rng);
            A[k].angular_velocity[c] = 0.01 / r * u(rng); B[k].angular_velocity[c] = 0.01 / r * u(rng);
        }
        model.initialiseBond(A[k], B[k], props.data() + size_t(k) * tbbm::TimoshenkoBeamBond::propertySize());
    }
    double sink = 0;
    auto t0 = std::chrono::steady_clock::now();
    for (int m = 0; m < M; ++m)
        for (int k = 0; k < N; ++k) {
            const tbbm::ContactResult res =
                model.calculateForce(A[k], B[k], dt, props.data() + size_t(k) * tbbm::TimoshenkoBeamBond::propertySize());
            sink += res.element1.force[0] + res.energy.total;
        }
    auto t1 = std::chrono::steady_clock::now();
    const double ns = std::chrono::duration<double, std::nano>(t1 - t0).count() / (double(N) * M);
    std::printf("calculateForce: %.1f ns per call (%d bonds x %d sweeps) [checksum %.17g]\n", ns, N, M, sink);
    return 0;
}
