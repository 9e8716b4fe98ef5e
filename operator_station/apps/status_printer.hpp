#pragma once
// The operator station's live status line. On a terminal it rewrites one line
// in place; into a file or a pipe, where a carriage return would make a log of
// one endless line, it writes a plain line every few seconds and the last
// state at the end.

#include <cstdio>
#include <string>

namespace telemill {

class StatusPrinter {
 public:
  static constexpr double kPlainPeriodS = 5.0;

  StatusPrinter(std::FILE* out, bool terminal, double plain_period_s = kPlainPeriodS);
  // The state at `elapsed_s`; called as often as the caller likes.
  void update(double elapsed_s, const std::string& line);
  // Ends the line (terminal) or writes the last state if not yet written.
  void finish();

 private:
  std::FILE* out_;
  bool terminal_;
  double period_s_;
  double next_plain_s_{0.0};
  std::size_t shown_chars_{0};
  std::string last_;
  bool last_written_{true};
  bool any_{false};
};

// Whether stdout is a terminal (not a file, pipe or /dev/null).
bool stdout_is_terminal();

}  // namespace telemill
