// Micro benchmark of the core's hot path on N bonds (random geometry near touching equal spheres,
// small random velocities), M sweeps, ns per bond-step:
//   single  tbbm::TimoshenkoBeamBond::calculateForce, one call per bond (the Law2 route)
//   batch   calculateForces over the flat list (bodies gathered as BodyState) + BondIncidence::sumLoads
//           (the bond-engine route), reported as the kernel alone and kernel + sum
// Bodies are shared as in a packing: bond k joins body k and body (k + 1 + k % 5) % N_bodies, with
// N_bodies = N / 5 (about the coordination of the benchmark packings). Build: benchmarks/Makefile.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "tbbm/tbbm.hpp"

using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
    const int N = argc > 1 ? std::atoi(argv[1]) : 134145;
    const int M = argc > 2 ? std::atoi(argv[2]) : 50;
    const int nb = std::max(2, N / 5);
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
    const int P = tbbm::TimoshenkoBeamBond::propertySize();
    // the bodies' velocities and a small jitter of their positions, shared by both runs
    std::vector<tbbm::ElementData> body(nb);
    for (int i = 0; i < nb; ++i) {
        body[i].id = i;
        body[i].radius = r;
        for (int c = 0; c < 3; ++c) {
            body[i].position[c] = 0.05 * r * u(rng);
            body[i].velocity[c] = 0.01 * u(rng);
            body[i].angular_velocity[c] = 0.01 / r * u(rng);
        }
    }
    std::vector<std::int32_t> ea(N), eb(N);
    std::vector<tbbm::ElementData> A(N), B(N);
    std::vector<double> props_single(size_t(N) * P), props_batch;
    for (int k = 0; k < N; ++k) {
        const int i = k % nb, j = (i + 1 + k % 5) % nb;
        ea[k] = std::min(i, j);
        eb[k] = std::max(i, j);
        A[k] = body[ea[k]];
        B[k] = body[eb[k]];
        double d[3] = {u(rng), u(rng), u(rng)}, n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        for (int c = 0; c < 3; ++c) B[k].position[c] = A[k].position[c] + 2 * r * d[c] / n;  // single: own geometry
        model.initialiseBond(A[k], B[k], props_single.data() + size_t(k) * P);
    }
    // batch: the bodies on a jittered diagonal line, 2r apart per index along each axis, so a bond
    // between bodies 1 to 5 indices apart is 2 sqrt(3) r to 10 sqrt(3) r long (the cost of a step
    // does not depend on the length); each bond created stress-free in that geometry
    std::vector<tbbm::BodyState> bs(nb);
    for (int i = 0; i < nb; ++i)
        for (int c = 0; c < 3; ++c) {
            bs[i].position[c] = body[i].position[c] + 2.0 * r * i;
            bs[i].velocity[c] = body[i].velocity[c];
            bs[i].angular_velocity[c] = body[i].angular_velocity[c];
        }
    props_batch.resize(size_t(N) * P);
    for (int k = 0; k < N; ++k) {
        tbbm::ElementData a = body[ea[k]], b = body[eb[k]];
        for (int c = 0; c < 3; ++c) { a.position[c] = bs[ea[k]].position[c]; b.position[c] = bs[eb[k]].position[c]; }
        model.initialiseBond(a, b, props_batch.data() + size_t(k) * P);
    }
    std::vector<tbbm::BondLoads> loads(N);
    tbbm::BondList list;
    list.end_a = ea.data();
    list.end_b = eb.data();
    list.props = props_batch.data();
    list.loads = loads.data();
    tbbm::BondIncidence inc;
    inc.build(size_t(nb), ea.data(), eb.data(), size_t(N));
    std::vector<double> force(3 * size_t(nb)), torque(3 * size_t(nb));

    double sink = 0;
    auto t0 = Clock::now();
    for (int m = 0; m < M; ++m)
        for (int k = 0; k < N; ++k) {
            const tbbm::ContactResult res = model.calculateForce(A[k], B[k], dt, props_single.data() + size_t(k) * P);
            sink += res.element1.force[0] + res.energy.total;
        }
    auto t1 = Clock::now();
    double kernel_ns = 0, sum_ns = 0, sink2 = 0;
    for (int m = 0; m < M; ++m) {
        auto s0 = Clock::now();
        model.calculateForces(bs.data(), list, 0, size_t(N), dt);
        auto s1 = Clock::now();
        inc.sumLoads(loads.data(), 0, size_t(nb), force.data(), torque.data());
        auto s2 = Clock::now();
        kernel_ns += std::chrono::duration<double, std::nano>(s1 - s0).count();
        sum_ns += std::chrono::duration<double, std::nano>(s2 - s1).count();
        sink2 += force[0] + torque[4];
    }
    const double single = std::chrono::duration<double, std::nano>(t1 - t0).count() / (double(N) * M);
    const double per = double(N) * M;
    std::printf("single calculateForce: %.1f ns per bond-step (%d bonds x %d sweeps) [checksum %.17g]\n", single, N, M, sink);
    std::printf("batch  calculateForces: %.1f ns per bond-step, + sumLoads %.1f = %.1f ns (%d bodies) [checksum %.17g]\n",
                kernel_ns / per, sum_ns / per, (kernel_ns + sum_ns) / per, nb, sink2);
    std::printf("bytes per bond: state %zu (props %d doubles + 2 int32 ends), loads %zu, incidence %.1f\n",
                size_t(P) * sizeof(double) + 2 * sizeof(std::int32_t), P, sizeof(tbbm::BondLoads),
                double(inc.bytes()) / N);
    return 0;
}
