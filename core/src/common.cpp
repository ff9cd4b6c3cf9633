#include "tbbm/common.hpp"

#include <charconv>
#include <cmath>
#include <utility>

namespace tbbm {

std::string formatNumber(double value) {
    if (std::isnan(value)) return "nan";
    if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
    char buffer[64];
    auto res = std::to_chars(buffer, buffer + sizeof buffer, value);
    return std::string(buffer, res.ptr);
}

ParameterError::ParameterError(std::string key, double value, const std::string& requirement)
    : std::invalid_argument(key + " = " + formatNumber(value) + ": " + requirement),
      key_(std::move(key)),
      value_(formatNumber(value)) {}

ParameterError::ParameterError(std::string key, std::string value_text, const std::string& requirement)
    : std::invalid_argument(key + " = " + value_text + ": " + requirement),
      key_(std::move(key)),
      value_(std::move(value_text)) {}

}  // namespace tbbm
