// Numbers in messages: scientific notation (std::to_string prints small residuals as 0.000000).
#pragma once

#include <cstdio>
#include <string>

namespace umdms::detail {
inline std::string sci(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3e", x);
  return buf;
}
}  // namespace umdms::detail
