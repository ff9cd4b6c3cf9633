// Types shared by the bond and contact models of the TBBM core (host independent, C++17).
#pragma once

#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace tbbm {

using Vec3 = std::array<double, 3>;

// One particle as the host sees it at step n (EDEM's element data, reduced to what the laws use).
struct ElementData {
    long id = 0;
    Vec3 position{};          // m, at step n
    Vec3 velocity{};          // m/s, leap-frog value at n-1/2
    Vec3 angular_velocity{};  // rad/s, leap-frog value at n-1/2
    double radius = 0;        // m
    double mass = 0;          // kg; used by Hertz-Mindlin only, 0 => density * 4/3 pi r^3
};

// A per-contact property the model asks the host to store (EDEM's custom property declaration).
struct PropertyDeclaration {
    std::string name;
    int elements;
    std::string unit;
    double initial;
};

// Force and torque the law applies to one element; elastic and dissipative parts kept apart.
struct ElementForces {
    Vec3 force{};
    Vec3 torque{};
    Vec3 dissipative_force{};
    Vec3 dissipative_torque{};
};

// A model parameter out of range; key() names it as the hosts spell it (e.g. "bond.young").
class ParameterError : public std::invalid_argument {
public:
    ParameterError(std::string key, double value, const std::string& requirement);
    ParameterError(std::string key, std::string value_text, const std::string& requirement);
    const std::string& key() const noexcept { return key_; }
    const std::string& value() const noexcept { return value_; }

private:
    std::string key_;
    std::string value_;
};

// Shortest text that reads back to the same double ("-1", "0.1", "inf", "nan").
std::string formatNumber(double value);

}  // namespace tbbm
