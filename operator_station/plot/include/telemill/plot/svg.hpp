#pragma once
// A small, dependency-free SVG chart writer: line series, reference lines,
// circles and on/off bands, with "nice" tick marks. Enough for the
// recording pictures; nothing more.

#include <filesystem>
#include <string>
#include <vector>

namespace telemill::plot {

struct Series {
  std::vector<double> x, y;
  std::string colour{"#1f77b4"};
  double width{1.5};
  std::string dash;  // SVG stroke-dasharray, empty = solid
  std::string label;
  bool markers{false};  // small dots at the points
};

struct Band {  // a row of on/off intervals (flags over time)
  std::string label;
  std::string colour;
  std::vector<std::pair<double, double>> on;  // [t0, t1] intervals
};

class Chart {
 public:
  Chart(std::string title, std::string x_label, std::string y_label)
      : title_(std::move(title)), x_label_(std::move(x_label)), y_label_(std::move(y_label)) {}

  void add(Series s) { series_.push_back(std::move(s)); }
  void hline(double y, std::string colour, std::string dash, std::string label);
  void circle(double cx, double cy, double r, std::string colour, std::string label);
  void bands(std::vector<Band> rows) { bands_ = std::move(rows); }
  void equal_aspect(bool on) { equal_ = on; }
  void x_range(double lo, double hi) {
    xr_ = {lo, hi};
    has_xr_ = true;
  }
  void y_range(double lo, double hi) {
    yr_ = {lo, hi};
    has_yr_ = true;
  }

  // SVG elements drawing the chart into the box (x, y, w, h) of a figure.
  std::string render(double x, double y, double w, double h) const;

 private:
  struct HLine {
    double y;
    std::string colour, dash, label;
  };
  struct Circle {
    double cx, cy, r;
    std::string colour, label;
  };
  std::string title_, x_label_, y_label_;
  std::vector<Series> series_;
  std::vector<HLine> hlines_;
  std::vector<Circle> circles_;
  std::vector<Band> bands_;
  bool equal_{false};
  bool has_xr_{false}, has_yr_{false};
  std::pair<double, double> xr_{0, 1}, yr_{0, 1};
};

class Figure {
 public:
  Figure(double width, double height, std::string title = {}) : w_(width), h_(height), title_(std::move(title)) {}
  void place(const Chart& c, double x, double y, double w, double h) { body_ += c.render(x, y, w, h); }
  void note(double x, double y, const std::string& text, double size = 11.0);
  // Throws std::runtime_error naming the file when it cannot be written.
  void save(const std::filesystem::path& file) const;

 private:
  double w_, h_;
  std::string title_;
  std::string body_;
};

// Keeps at most max_points of (x, y), evenly, always the last one.
void decimate(std::vector<double>& x, std::vector<double>& y, std::size_t max_points);
std::string escape(const std::string& s);

}  // namespace telemill::plot
