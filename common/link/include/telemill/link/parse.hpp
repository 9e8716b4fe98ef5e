#pragma once
// Parsing of link options given as text (command line, config files).
// Every function throws std::invalid_argument with a message that names the
// option and quotes the bad text; none of them is used in a loop.

#include <chrono>
#include <string>
#include <string_view>

namespace telemill::link {

// "250ms", "1.3s", "20min", "80us", "1h", "0". A number other than zero needs
// a unit (ns, us, ms, s, min, h); negative durations are refused.
std::chrono::nanoseconds parse_duration(std::string_view text, std::string_view what);

// "0.03" or "3%": a probability in [0, 1].
double parse_probability(std::string_view text, std::string_view what);

// A finite number, optionally restricted to [lo, hi].
double parse_number(std::string_view text, std::string_view what, double lo, double hi);

// "250ms" back from a duration, for messages and summaries.
std::string format_duration(std::chrono::nanoseconds d);

}  // namespace telemill::link
