#include "status_printer.hpp"

#include <unistd.h>

namespace telemill {

StatusPrinter::StatusPrinter(std::FILE* out, bool terminal, double plain_period_s)
    : out_(out), terminal_(terminal), period_s_(plain_period_s > 0.0 ? plain_period_s : kPlainPeriodS) {}

void StatusPrinter::update(double elapsed_s, const std::string& line) {
  any_ = true;
  if (terminal_) {
    // Spaces over what is left of a longer previous line.
    const std::size_t pad = shown_chars_ > line.size() ? shown_chars_ - line.size() : 0;
    std::fprintf(out_, "\r%s%*s", line.c_str(), static_cast<int>(pad), "");
    shown_chars_ = line.size();
    std::fflush(out_);
    return;
  }
  last_ = line;
  last_written_ = false;
  if (elapsed_s < next_plain_s_) return;
  while (next_plain_s_ <= elapsed_s) next_plain_s_ += period_s_;
  std::fprintf(out_, "%s\n", line.c_str());
  std::fflush(out_);
  last_written_ = true;
}

void StatusPrinter::finish() {
  if (!any_) return;
  if (terminal_) {
    std::fprintf(out_, "\n");
  } else if (!last_written_) {
    std::fprintf(out_, "%s\n", last_.c_str());
  }
  std::fflush(out_);
  last_written_ = true;
  any_ = false;
}

bool stdout_is_terminal() {
  return ::isatty(STDOUT_FILENO) == 1;
}

}  // namespace telemill
