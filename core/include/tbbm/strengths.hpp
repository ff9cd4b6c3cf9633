// Reproducible per-bond strengths (bond-algorithm.md section 5; paper eqs 32-34).
#pragma once

#include <cstdint>

namespace tbbm {

// SplitMix64 finaliser; splitmix64(0) == 0xE220A8397B1DCDAF.
std::uint64_t splitmix64(std::uint64_t z) noexcept;

// One standard normal per bond from (seed, a, b), a = smaller id; Box-Muller on two hashed uniforms.
double bondStandardNormal(std::uint64_t seed, long a, long b) noexcept;

// How eq 34's "limited to between zero and twice the mean" is read (bond-algorithm.md section 5):
// Clip: S = clip(mean (1 + cov N), 0, 2 mean) -- a tenth of the bonds at cov 0.8 get S = 0;
// Truncate: N is redrawn (a fixed hash chain) until |N| max(cov) <= 1 -- a truncated normal.
enum class StrengthLimit : int { Clip = 0, Truncate = 1 };

// The standard normal of bond (a, b) under a limit: Clip gives bondStandardNormal; Truncate the
// first draw of the chain with |N| <= bound (bound = 1 / max cov; after kMaxRedraws draws, clipped).
constexpr int kMaxRedraws = 1000;
double bondStandardNormal(std::uint64_t seed, long a, long b, StrengthLimit limit, double bound) noexcept;

// S = clip(mean (1 + cov N), 0, 2 mean) (eqs 32-34); mean = inf gives inf (no check of that mode).
double drawStrength(double mean, double cov, double standard_normal) noexcept;

struct BondStrengths {
    double tensile;
    double compressive;
    double shear;
};

// The three strengths of bond (a, b), sharing one N; the ids may be given in either order. The default
// limit is the scene's (truncate), so a caller who omits it gets what every host draws.
BondStrengths drawBondStrengths(std::uint64_t seed, long id_a, long id_b, double tensile_mean,
                                double compressive_mean, double shear_mean, double cov_tensile,
                                double cov_compressive, double cov_shear,
                                StrengthLimit limit = StrengthLimit::Truncate) noexcept;

}  // namespace tbbm
