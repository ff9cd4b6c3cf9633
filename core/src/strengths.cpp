#include "tbbm/strengths.hpp"

#include <algorithm>
#include <cmath>

namespace tbbm {

std::uint64_t splitmix64(std::uint64_t z) noexcept {
    z += 0x9E3779B97F4A7C15ULL;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

double bondStandardNormal(std::uint64_t seed, long a, long b) noexcept {
    if (a > b) std::swap(a, b);  // canonical order: the bond draws the same N from either side
    const double two53 = 9007199254740992.0;  // 2^53
    const std::uint64_t h = splitmix64(splitmix64(splitmix64(seed) ^ static_cast<std::uint64_t>(a)) ^
                                       static_cast<std::uint64_t>(b));
    const double u1 = (static_cast<double>(h >> 11) + 0.5) / two53;  // in (0, 1): log is finite
    const double u2 = static_cast<double>(splitmix64(h) >> 11) / two53;
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

double drawStrength(double mean, double cov, double standard_normal) noexcept {
    if (std::isinf(mean)) return mean;  // unbreakable in this mode
    return std::clamp(mean * (1.0 + cov * standard_normal), 0.0, 2.0 * mean);  // eqs 32-34
}

BondStrengths drawBondStrengths(std::uint64_t seed, long id_a, long id_b, double tensile_mean,
                                double compressive_mean, double shear_mean, double cov_tensile,
                                double cov_compressive, double cov_shear) noexcept {
    const double n = bondStandardNormal(seed, id_a, id_b);
    return {drawStrength(tensile_mean, cov_tensile, n), drawStrength(compressive_mean, cov_compressive, n),
            drawStrength(shear_mean, cov_shear, n)};
}

}  // namespace tbbm
