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

namespace {
constexpr double kTwo53 = 9007199254740992.0;  // 2^53

std::uint64_t bondHash(std::uint64_t seed, long a, long b) noexcept {
    if (a > b) std::swap(a, b);  // canonical order: the bond draws the same N from either side
    return splitmix64(splitmix64(splitmix64(seed) ^ static_cast<std::uint64_t>(a)) ^ static_cast<std::uint64_t>(b));
}

// Box-Muller on the uniforms of hash h and of g = splitmix64(h).
double normalFromHash(std::uint64_t h, std::uint64_t g) noexcept {
    const double u1 = (static_cast<double>(h >> 11) + 0.5) / kTwo53;  // in (0, 1): log is finite
    const double u2 = static_cast<double>(g >> 11) / kTwo53;
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}
}  // namespace

double bondStandardNormal(std::uint64_t seed, long a, long b) noexcept {
    const std::uint64_t h = bondHash(seed, a, b);
    return normalFromHash(h, splitmix64(h));
}

double bondStandardNormal(std::uint64_t seed, long a, long b, StrengthLimit limit, double bound) noexcept {
    std::uint64_t h = bondHash(seed, a, b);
    std::uint64_t g = splitmix64(h);
    double n = normalFromHash(h, g);
    if (limit != StrengthLimit::Truncate || !(bound < INFINITY)) return n;
    for (int k = 1; std::abs(n) > bound && k < kMaxRedraws; ++k) {  // draw k of the chain h <- splitmix64(g)
        h = splitmix64(g);
        g = splitmix64(h);
        n = normalFromHash(h, g);
    }
    return n;  // beyond kMaxRedraws (bound below ~0.003) the caller's clip applies
}

double drawStrength(double mean, double cov, double standard_normal) noexcept {
    if (std::isinf(mean)) return mean;  // unbreakable in this mode
    return std::clamp(mean * (1.0 + cov * standard_normal), 0.0, 2.0 * mean);  // eqs 32-34
}

BondStrengths drawBondStrengths(std::uint64_t seed, long id_a, long id_b, double tensile_mean,
                                double compressive_mean, double shear_mean, double cov_tensile,
                                double cov_compressive, double cov_shear, StrengthLimit limit) noexcept {
    // bound on |N| that keeps every finite strength within [0, 2 mean]
    double cov_max = 0;
    if (std::isfinite(tensile_mean)) cov_max = std::max(cov_max, cov_tensile);
    if (std::isfinite(compressive_mean)) cov_max = std::max(cov_max, cov_compressive);
    if (std::isfinite(shear_mean)) cov_max = std::max(cov_max, cov_shear);
    const double bound = cov_max > 0 ? 1.0 / cov_max : INFINITY;
    const double n = bondStandardNormal(seed, id_a, id_b, limit, bound);
    return {drawStrength(tensile_mean, cov_tensile, n), drawStrength(compressive_mean, cov_compressive, n),
            drawStrength(shear_mean, cov_shear, n)};
}

}  // namespace tbbm
