#pragma once
/// @file text_format.hpp
/// How numbers are written in messages and reports: the one place for their formats.

#include <string>

namespace slipsweep {

/// The shortest text that reads back as exactly `v` ("0.1", "1e-05", "nan").
std::string shortest(double v);
/// `v` to `digits` significant digits, printf's "%.<digits>g" ("20000", "1.5e-07").
std::string significant(double v, int digits);
/// `v` > 0 to 3 significant digits, rounded up ("5.43e-20" for 5.421e-20): a lower bound
/// that the number shown satisfies.
std::string rounded_up(double v);
/// `v` > 0 to 3 significant digits, rounded down: an upper bound that the number shown
/// satisfies.
std::string rounded_down(double v);

}  // namespace slipsweep
