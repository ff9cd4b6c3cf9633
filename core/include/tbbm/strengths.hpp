// Reproducible per-bond strengths (bond-algorithm.md section 5; paper eqs 32-34).
#pragma once

#include <cstdint>

namespace tbbm {

// SplitMix64 finaliser; splitmix64(0) == 0xE220A8397B1DCDAF.
std::uint64_t splitmix64(std::uint64_t z) noexcept;

// One standard normal per bond from (seed, a, b), a = smaller id; Box-Muller on two hashed uniforms.
double bondStandardNormal(std::uint64_t seed, long a, long b) noexcept;

// S = clip(mean (1 + cov N), 0, 2 mean) (eqs 32-34); mean = inf gives inf (no check of that mode).
double drawStrength(double mean, double cov, double standard_normal) noexcept;

struct BondStrengths {
    double tensile;
    double compressive;
    double shear;
};

// The three strengths of bond (a, b), sharing one N; the ids may be given in either order.
BondStrengths drawBondStrengths(std::uint64_t seed, long id_a, long id_b, double tensile_mean,
                                double compressive_mean, double shear_mean, double cov_tensile,
                                double cov_compressive, double cov_shear) noexcept;

}  // namespace tbbm
