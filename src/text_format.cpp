/// @file text_format.cpp
/// Number formats of messages and reports (text_format.hpp).
#include "text_format.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace slipsweep {
namespace {

/// 3 significant digits of `v`, stepped from the nearest such number towards `step`'s sign
/// until `holds(shown)`.
template <class Holds>
std::string three_digits(double v, double toward, Holds holds) {
  const double scale = std::pow(10.0, std::floor(std::log10(v)) - 2);
  for (double shown = (toward > 0 ? std::ceil(v / scale) : std::floor(v / scale)) * scale;; shown += toward * scale) {
    const std::string text = significant(shown, 3);
    if (holds(std::strtod(text.c_str(), nullptr))) return text;
  }
}

}  // namespace

std::string shortest(double v) {
  if (std::isnan(v)) return "nan";
  char buf[32];
  return std::string(buf, std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general).ptr);
}

std::string significant(double v, int digits) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

std::string rounded_up(double v) {
  return three_digits(v, +1.0, [v](double shown) { return shown >= v; });
}

std::string rounded_down(double v) {
  return three_digits(v, -1.0, [v](double shown) { return shown <= v; });
}

}  // namespace slipsweep
