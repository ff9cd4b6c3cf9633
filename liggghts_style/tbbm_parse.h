// Keyword values of the tbbm fixes: one strict number parser for all of them (a value that is not
// wholly a finite number is refused, so each fix can name the keyword in its error).
#pragma once

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>

namespace tbbm_parse {

// A finite double; with allow_inf also "inf"/"INF" (+infinity, e.g. "never").
inline bool to_number(const char *s, double &out, bool allow_inf = false) {
  if (allow_inf && (std::strcmp(s, "inf") == 0 || std::strcmp(s, "INF") == 0)) { out = INFINITY; return true; }
  char *end = nullptr;
  errno = 0;
  out = std::strtod(s, &end);
  return !(end == s || *end != '\0' || errno == ERANGE || !std::isfinite(out));
}

inline bool to_int(const char *s, long long &out) {
  char *end = nullptr;
  errno = 0;
  out = std::strtoll(s, &end, 10);
  return !(end == s || *end != '\0' || errno == ERANGE);
}

}  // namespace tbbm_parse
