#include "telemill/link/parse.hpp"

#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace telemill::link {

namespace {

std::string quote(std::string_view what, std::string_view text) {
  return std::string(what) + " = '" + std::string(text) + "'";
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// Splits "1.3ms" into 1.3 and "ms"; throws when there is no leading number.
double leading_number(std::string_view text, std::string_view what, std::string_view& rest) {
  const std::string buf(text);
  const char* begin = buf.c_str();
  char* end = nullptr;
  const double v = std::strtod(begin, &end);
  if (end == begin) {
    throw std::invalid_argument(quote(what, text) + ": expected a number");
  }
  if (!std::isfinite(v)) {
    throw std::invalid_argument(quote(what, text) + ": not a finite number");
  }
  rest = text.substr(static_cast<std::size_t>(end - begin));
  return v;
}

}  // namespace

std::chrono::nanoseconds parse_duration(std::string_view text, std::string_view what) {
  const std::string_view t = trim(text);
  if (t.empty()) throw std::invalid_argument(quote(what, text) + ": empty duration");
  std::string_view unit;
  const double v = leading_number(t, what, unit);
  unit = trim(unit);
  if (v < 0.0) throw std::invalid_argument(quote(what, text) + ": a duration cannot be negative");
  double scale_ns = 0.0;
  if (unit == "ns")
    scale_ns = 1.0;
  else if (unit == "us" || unit == "\xC2\xB5s")
    scale_ns = 1e3;
  else if (unit == "ms")
    scale_ns = 1e6;
  else if (unit == "s")
    scale_ns = 1e9;
  else if (unit == "min")
    scale_ns = 60e9;
  else if (unit == "h")
    scale_ns = 3600e9;
  else if (unit.empty() && v == 0.0)
    scale_ns = 1.0;
  else if (unit.empty()) {
    throw std::invalid_argument(quote(what, text) + ": a duration needs a unit (ns, us, ms, s, min, h), e.g. '250ms'");
  } else {
    throw std::invalid_argument(quote(what, text) + ": unknown unit '" + std::string(unit) +
                                "' (use ns, us, ms, s, min or h)");
  }
  const double ns = v * scale_ns;
  if (ns > 9.0e18) throw std::invalid_argument(quote(what, text) + ": duration too long");
  return std::chrono::nanoseconds{static_cast<std::int64_t>(std::llround(ns))};
}

double parse_probability(std::string_view text, std::string_view what) {
  const std::string_view t = trim(text);
  if (t.empty()) throw std::invalid_argument(quote(what, text) + ": empty probability");
  std::string_view rest;
  double v = leading_number(t, what, rest);
  rest = trim(rest);
  if (rest == "%") {
    v /= 100.0;
  } else if (!rest.empty()) {
    throw std::invalid_argument(quote(what, text) + ": expected a fraction like 0.03 or a percentage like 3%");
  }
  if (v < 0.0 || v > 1.0) {
    throw std::invalid_argument(quote(what, text) + ": a probability must lie in [0, 1] (0%..100%)");
  }
  return v;
}

double parse_number(std::string_view text, std::string_view what, double lo, double hi) {
  const std::string_view t = trim(text);
  std::string_view rest;
  const double v = leading_number(t, what, rest);
  if (!trim(rest).empty()) throw std::invalid_argument(quote(what, text) + ": trailing characters after the number");
  if (v < lo || v > hi) {
    throw std::invalid_argument(quote(what, text) + ": must lie in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                                "]");
  }
  return v;
}

std::string format_duration(std::chrono::nanoseconds d) {
  const auto ns = d.count();
  auto fmt = [](double v, const char* unit) {
    std::string s = std::to_string(v);
    // trim trailing zeros of the fixed format
    while (!s.empty() && s.back() == '0') s.pop_back();
    if (!s.empty() && s.back() == '.') s.pop_back();
    return s + unit;
  };
  if (ns == 0) return "0s";
  if (ns % 60'000'000'000 == 0) return fmt(static_cast<double>(ns) / 60e9, "min");
  if (ns >= 1'000'000'000) return fmt(static_cast<double>(ns) / 1e9, "s");
  if (ns >= 1'000'000) return fmt(static_cast<double>(ns) / 1e6, "ms");
  if (ns >= 1'000) return fmt(static_cast<double>(ns) / 1e3, "us");
  return fmt(static_cast<double>(ns), "ns");
}

}  // namespace telemill::link
