// Critical time steps (bond-algorithm.md section 3; paper eqs 38-40).
#pragma once

#include <cstddef>
#include <vector>

namespace tbbm {

// dt_R = pi r_min sqrt(rho / G_p) / (0.1631 nu_p + 0.8766), G_p = E_p / (2 (1 + nu_p)) (eqs 38-40).
double rayleighTimeStep(double r_min, double density, double young, double poisson);

// One bond of the network: particle indices (0-based) and its stiffness terms K1..K6.
struct BondStiffness {
    std::size_t i, j;
    double K1, K2, K3, K4, K5, K6;
};

struct BondedTimeStep {
    double dt_bond;     // s, paper's per-bond estimate: min 2 sqrt(m_min/max(K1,K2)), 2 sqrt(I_min/max(K4,K5))
    double dt_network;  // s, block Gershgorin bound dt_G = 2 / omega_max
};

// mass[p], inertia[p] for every particle; blocked_translation / blocked_rotation may be null
// (nothing blocked): non-zero when that particle's whole group of three DOFs is blocked.
// Blocking only removes rows from the Gershgorin bound; dt_bond ignores it (the paper's estimate).
// No bonds (or only blocked rows) give +inf. Throws std::invalid_argument for bad indices/masses.
BondedTimeStep bondedTimeStep(const BondStiffness* bonds, std::size_t n_bonds, const double* mass,
                              const double* inertia, std::size_t n_particles,
                              const unsigned char* blocked_translation = nullptr,
                              const unsigned char* blocked_rotation = nullptr);

BondedTimeStep bondedTimeStep(const std::vector<BondStiffness>& bonds, const std::vector<double>& mass,
                              const std::vector<double>& inertia,
                              const std::vector<unsigned char>& blocked_translation = {},
                              const std::vector<unsigned char>& blocked_rotation = {});

// 1 / sqrt(1 + alpha): Cundall's non-viscous damping scales a force by up to (1 + alpha), and the
// leap-frog oscillator with it goes unstable just above dt = 2 / omega / sqrt(1 + alpha) (measured,
// bond-algorithm.md section 3). Throws ParameterError unless 0 <= alpha < 1.
double dampingTimeStepFactor(double alpha);

// dt_crit = min(dt_b, dt_G, dt_R if non-bonded contacts are active) x dampingTimeStepFactor(damping):
// the one critical step every host uses (the NumPy twin is tbbm.reference.timestep.critical_time_step).
// damping has no default: an undamped step is 22 % longer than a damped one at alpha 0.5, so a caller
// must say which it runs (0 for none).
double criticalTimeStep(const BondedTimeStep& bonded, double dt_rayleigh, bool contacts, double damping);

}  // namespace tbbm
