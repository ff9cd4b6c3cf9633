#include "tbbm/time_step.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "tbbm/common.hpp"

namespace tbbm {

double rayleighTimeStep(double r_min, double density, double young, double poisson) {
    if (!(r_min > 0)) throw ParameterError("particle.radius_min", r_min, "must be > 0");
    if (!(density > 0)) throw ParameterError("particle.density", density, "must be > 0");
    if (!(young > 0)) throw ParameterError("particle.young", young, "must be > 0");
    if (!(poisson >= 0 && poisson < 0.5)) throw ParameterError("particle.poisson", poisson, "must be in [0, 0.5)");
    const double G = young / (2.0 * (1.0 + poisson));
    return M_PI * r_min * std::sqrt(density / G) / (0.1631 * poisson + 0.8766);  // Rayleigh wave, eqs 38-40
}

BondedTimeStep bondedTimeStep(const BondStiffness* bonds, std::size_t n_bonds, const double* mass,
                              const double* inertia, std::size_t n_particles,
                              const unsigned char* blocked_translation, const unsigned char* blocked_rotation) {
    const double inf = std::numeric_limits<double>::infinity();
    for (std::size_t p = 0; p < n_particles; ++p)
        if (!(mass[p] > 0) || !(inertia[p] > 0))
            throw std::invalid_argument("bondedTimeStep: particle " + std::to_string(p) +
                                        " needs mass > 0 and inertia > 0");
    std::vector<double> row_t(n_particles, 0.0), row_r(n_particles, 0.0);
    double dt_b = inf;
    for (std::size_t k = 0; k < n_bonds; ++k) {
        const BondStiffness& B = bonds[k];
        if (B.i >= n_particles || B.j >= n_particles || B.i == B.j)
            throw std::invalid_argument("bondedTimeStep: bond " + std::to_string(k) + " has bad particle indices");
        const double KT = std::max(B.K1, B.K2), KR = std::max(B.K4, B.K5), KRc = std::max(B.K4, std::abs(B.K6));
        // Paper's single-DOF estimate per bond (eqs 38-40).
        const double m_min = std::min(mass[B.i], mass[B.j]), I_min = std::min(inertia[B.i], inertia[B.j]);
        dt_b = std::min(dt_b, std::min(2.0 * std::sqrt(m_min / KT), 2.0 * std::sqrt(I_min / KR)));
        // Block Gershgorin rows of M^-1/2 K M^-1/2, both ends of the bond.
        for (int end = 0; end < 2; ++end) {
            const std::size_t i = end == 0 ? B.i : B.j, j = end == 0 ? B.j : B.i;
            const double mi = mass[i], mj = mass[j], Ii = inertia[i], Ij = inertia[j];
            row_t[i] += KT / mi + KT / std::sqrt(mi * mj) + B.K3 / std::sqrt(mi * Ii) + B.K3 / std::sqrt(mi * Ij);
            row_r[i] += B.K3 / std::sqrt(Ii * mi) + B.K3 / std::sqrt(Ii * mj) + KR / Ii + KRc / std::sqrt(Ii * Ij);
        }
    }
    double omega2 = 0.0;
    for (std::size_t p = 0; p < n_particles; ++p) {
        if (!(blocked_translation && blocked_translation[p])) omega2 = std::max(omega2, row_t[p]);
        if (!(blocked_rotation && blocked_rotation[p])) omega2 = std::max(omega2, row_r[p]);
    }
    return {dt_b, omega2 > 0 ? 2.0 / std::sqrt(omega2) : inf};  // leap-frog stable for dt <= 2/omega_max
}

BondedTimeStep bondedTimeStep(const std::vector<BondStiffness>& bonds, const std::vector<double>& mass,
                              const std::vector<double>& inertia, const std::vector<unsigned char>& blocked_translation,
                              const std::vector<unsigned char>& blocked_rotation) {
    if (inertia.size() != mass.size() || (!blocked_translation.empty() && blocked_translation.size() != mass.size()) ||
        (!blocked_rotation.empty() && blocked_rotation.size() != mass.size()))
        throw std::invalid_argument("bondedTimeStep: per-particle arrays differ in length");
    return bondedTimeStep(bonds.data(), bonds.size(), mass.data(), inertia.data(), mass.size(),
                          blocked_translation.empty() ? nullptr : blocked_translation.data(),
                          blocked_rotation.empty() ? nullptr : blocked_rotation.data());
}

double dampingTimeStepFactor(double alpha) {
    if (!(alpha >= 0 && alpha < 1)) throw ParameterError("simulation.damping", alpha, "must be in [0, 1)");
    return 1.0 / std::sqrt(1.0 + alpha);
}

double criticalTimeStep(const BondedTimeStep& bonded, double dt_rayleigh, bool contacts, double damping) {
    const double dt = std::min(bonded.dt_bond, bonded.dt_network);
    return (contacts ? std::min(dt, dt_rayleigh) : dt) * dampingTimeStepFactor(damping);
}

}  // namespace tbbm
