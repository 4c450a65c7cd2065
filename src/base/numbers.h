// NaN and infinity as doubles. The C macros NAN and INFINITY are floats, which a double
// expression promotes silently (-Wdouble-promotion flags each): polyopt's code says kNaN and
// kInfinity where it means the double.
#pragma once

#include <limits>

namespace polyopt {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
inline constexpr double kInfinity = std::numeric_limits<double>::infinity();

}  // namespace polyopt
