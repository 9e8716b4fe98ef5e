#include "telemill/plot/svg.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace telemill::plot {
namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f", v);
  return buf;
}

std::string tick_text(double v, double step) {
  char buf[32];
  const int decimals = step >= 1.0 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
  std::snprintf(buf, sizeof(buf), "%.*f", std::min(decimals, 6), std::abs(v) < step * 1e-6 ? 0.0 : v);
  return buf;
}

double nice_step(double span, int target_ticks) {
  const double raw = span / std::max(1, target_ticks);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  const double nice = f < 1.5 ? 1.0 : f < 3.5 ? 2.0 : f < 7.5 ? 5.0 : 10.0;
  return nice * mag;
}

void expand(std::pair<double, double>& r, double v) {
  if (!std::isfinite(v)) return;
  r.first = std::min(r.first, v);
  r.second = std::max(r.second, v);
}

}  // namespace

std::string escape(const std::string& s) {
  std::string r;
  for (char c : s) {
    switch (c) {
      case '<': r += "&lt;"; break;
      case '>': r += "&gt;"; break;
      case '&': r += "&amp;"; break;
      case '"': r += "&quot;"; break;
      default: r += c;
    }
  }
  return r;
}

void decimate(std::vector<double>& x, std::vector<double>& y, std::size_t max_points) {
  if (x.size() <= max_points || max_points < 2) return;
  const std::size_t step = (x.size() + max_points - 1) / max_points;
  std::vector<double> nx, ny;
  std::size_t last = 0;
  for (std::size_t i = 0; i < x.size(); i += step) {
    nx.push_back(x[i]);
    ny.push_back(y[i]);
    last = i;
  }
  if (last + 1 != x.size()) {
    nx.push_back(x[x.size() - 1]);
    ny.push_back(y[y.size() - 1]);
  }
  x.swap(nx);
  y.swap(ny);
}

void Chart::hline(double y, std::string colour, std::string dash, std::string label) {
  hlines_.push_back({y, std::move(colour), std::move(dash), std::move(label)});
}

void Chart::circle(double cx, double cy, double r, std::string colour, std::string label) {
  circles_.push_back({cx, cy, r, std::move(colour), std::move(label)});
}

std::string Chart::render(double bx, double by, double bw, double bh) const {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::pair<double, double> xr{kInf, -kInf}, yr{kInf, -kInf};
  for (const auto& s : series_) {
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) {
        expand(xr, s.x[i]);
        expand(yr, s.y[i]);
      }
    }
  }
  for (const auto& b : bands_) {
    for (const auto& iv : b.on) {
      expand(xr, iv.first);
      expand(xr, iv.second);
    }
  }
  for (const auto& h : hlines_) expand(yr, h.y);
  if (has_xr_) xr = xr_;
  if (has_yr_) yr = yr_;
  if (!(xr.first <= xr.second)) xr = {0.0, 1.0};
  if (!bands_.empty()) yr = {0.0, static_cast<double>(bands_.size())};
  if (!(yr.first <= yr.second)) yr = {0.0, 1.0};
  auto pad = [](std::pair<double, double>& r, double frac) {
    double span = r.second - r.first;
    if (span <= 0.0) span = std::max(1e-3, std::abs(r.first) * 0.1);
    r.first -= frac * span;
    r.second += frac * span;
  };
  if (!has_xr_) pad(xr, 0.02);
  if (!has_yr_ && bands_.empty()) pad(yr, 0.05);

  // Plot area inside the box: room for title, labels, ticks and legend.
  const double left = bx + (bands_.empty() ? 70.0 : 120.0), right = bx + bw - 15.0;
  const double top = by + 30.0, bottom = by + bh - 45.0;
  double pw = right - left, ph = bottom - top;
  if (equal_) {
    // Same mm per pixel on both axes: grow the smaller data range.
    const double sx = (xr.second - xr.first) / pw, sy = (yr.second - yr.first) / ph;
    if (sx > sy) {
      const double mid = 0.5 * (yr.first + yr.second), half = 0.5 * sx * ph;
      yr = {mid - half, mid + half};
    } else {
      const double mid = 0.5 * (xr.first + xr.second), half = 0.5 * sy * pw;
      xr = {mid - half, mid + half};
    }
  }
  auto X = [&](double v) { return left + (v - xr.first) / (xr.second - xr.first) * pw; };
  auto Y = [&](double v) { return bottom - (v - yr.first) / (yr.second - yr.first) * ph; };

  std::ostringstream o;
  o << "<g font-family=\"sans-serif\" font-size=\"11\">\n";
  o << "<text x=\"" << num(bx + bw / 2) << "\" y=\"" << num(by + 18) << "\" text-anchor=\"middle\" font-size=\"13\" "
    << "font-weight=\"bold\">" << escape(title_) << "</text>\n";
  o << "<defs><clipPath id=\"c" << static_cast<long>(bx * 7 + by * 13) << "\"><rect x=\"" << num(left) << "\" y=\""
    << num(top) << "\" width=\"" << num(pw) << "\" height=\"" << num(ph) << "\"/></clipPath></defs>\n";
  o << "<rect x=\"" << num(left) << "\" y=\"" << num(top) << "\" width=\"" << num(pw) << "\" height=\"" << num(ph)
    << "\" fill=\"white\" stroke=\"#333\"/>\n";
  // Ticks and grid.
  const double xs = nice_step(xr.second - xr.first, 8);
  for (double v = std::ceil(xr.first / xs) * xs; v <= xr.second + 1e-9 * xs; v += xs) {
    o << "<line x1=\"" << num(X(v)) << "\" y1=\"" << num(top) << "\" x2=\"" << num(X(v)) << "\" y2=\"" << num(bottom)
      << "\" stroke=\"#e4e4e4\"/>\n";
    o << "<text x=\"" << num(X(v)) << "\" y=\"" << num(bottom + 14) << "\" text-anchor=\"middle\">" << tick_text(v, xs)
      << "</text>\n";
  }
  if (bands_.empty()) {
    const double ys = nice_step(yr.second - yr.first, 6);
    for (double v = std::ceil(yr.first / ys) * ys; v <= yr.second + 1e-9 * ys; v += ys) {
      o << "<line x1=\"" << num(left) << "\" y1=\"" << num(Y(v)) << "\" x2=\"" << num(right) << "\" y2=\"" << num(Y(v))
        << "\" stroke=\"#e4e4e4\"/>\n";
      o << "<text x=\"" << num(left - 5) << "\" y=\"" << num(Y(v) + 4) << "\" text-anchor=\"end\">" << tick_text(v, ys)
        << "</text>\n";
    }
  }
  o << "<text x=\"" << num(left + pw / 2) << "\" y=\"" << num(bottom + 32) << "\" text-anchor=\"middle\">"
    << escape(x_label_) << "</text>\n";
  if (!y_label_.empty()) {
    o << "<text transform=\"translate(" << num(bx + 16) << "," << num(top + ph / 2)
      << ") rotate(-90)\" text-anchor=\"middle\">" << escape(y_label_) << "</text>\n";
  }
  o << "<g clip-path=\"url(#c" << static_cast<long>(bx * 7 + by * 13) << ")\">\n";
  for (std::size_t r = 0; r < bands_.size(); ++r) {
    const auto& b = bands_[r];
    const double y0 = Y(static_cast<double>(bands_.size() - r)), y1 = Y(static_cast<double>(bands_.size() - r - 1));
    for (const auto& iv : b.on) {
      o << "<rect x=\"" << num(X(iv.first)) << "\" y=\"" << num(y0 + 3) << "\" width=\""
        << num(std::max(0.8, X(iv.second) - X(iv.first))) << "\" height=\"" << num(y1 - y0 - 6) << "\" fill=\""
        << b.colour << "\"/>\n";
    }
  }
  for (const auto& c : circles_) {
    o << "<ellipse cx=\"" << num(X(c.cx)) << "\" cy=\"" << num(Y(c.cy)) << "\" rx=\"" << num(X(c.cx + c.r) - X(c.cx))
      << "\" ry=\"" << num(Y(c.cy) - Y(c.cy + c.r)) << "\" fill=\"#f1e3c8\" stroke=\"" << c.colour << "\"/>\n";
  }
  for (const auto& h : hlines_) {
    o << "<line x1=\"" << num(left) << "\" y1=\"" << num(Y(h.y)) << "\" x2=\"" << num(right) << "\" y2=\""
      << num(Y(h.y)) << "\" stroke=\"" << h.colour << "\" stroke-width=\"1.2\"";
    if (!h.dash.empty()) o << " stroke-dasharray=\"" << h.dash << "\"";
    o << "/>\n";
  }
  for (const auto& s : series_) {
    // Break the line at missing values.
    bool open = false;
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      const bool ok = std::isfinite(s.x[i]) && std::isfinite(s.y[i]);
      if (ok && !open) {
        o << "<polyline fill=\"none\" stroke=\"" << s.colour << "\" stroke-width=\"" << s.width << "\"";
        if (!s.dash.empty()) o << " stroke-dasharray=\"" << s.dash << "\"";
        o << " stroke-linejoin=\"round\" points=\"";
        open = true;
      }
      if (ok) o << num(X(s.x[i])) << "," << num(Y(s.y[i])) << " ";
      if (!ok && open) {
        o << "\"/>\n";
        open = false;
      }
    }
    if (open) o << "\"/>\n";
    if (s.markers) {
      for (std::size_t i = 0; i < s.x.size(); ++i) {
        if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) {
          o << "<circle cx=\"" << num(X(s.x[i])) << "\" cy=\"" << num(Y(s.y[i])) << "\" r=\"2.2\" fill=\"" << s.colour
            << "\"/>\n";
        }
      }
    }
  }
  o << "</g>\n";
  // Band labels on the left; legend top-right.
  for (std::size_t r = 0; r < bands_.size(); ++r) {
    const double yc = 0.5 * (Y(static_cast<double>(bands_.size() - r)) + Y(static_cast<double>(bands_.size() - r - 1)));
    o << "<text x=\"" << num(left - 6) << "\" y=\"" << num(yc + 4) << "\" text-anchor=\"end\">"
      << escape(bands_[r].label) << "</text>\n";
  }
  double ly = top + 14;
  auto legend = [&](const std::string& label, const std::string& colour, const std::string& dash, double width) {
    if (label.empty()) return;
    o << "<line x1=\"" << num(right - 150) << "\" y1=\"" << num(ly - 4) << "\" x2=\"" << num(right - 122) << "\" y2=\""
      << num(ly - 4) << "\" stroke=\"" << colour << "\" stroke-width=\"" << width << "\"";
    if (!dash.empty()) o << " stroke-dasharray=\"" << dash << "\"";
    o << "/>\n<text x=\"" << num(right - 116) << "\" y=\"" << num(ly) << "\">" << escape(label) << "</text>\n";
    ly += 15;
  };
  if (!series_.empty() || !hlines_.empty() || !circles_.empty()) {
    std::size_t n = 0;
    for (const auto& s : series_) n += s.label.empty() ? 0u : 1u;
    for (const auto& h : hlines_) n += h.label.empty() ? 0u : 1u;
    for (const auto& c : circles_) n += c.label.empty() ? 0u : 1u;
    if (n > 0) {
      o << "<rect x=\"" << num(right - 156) << "\" y=\"" << num(top + 2) << "\" width=\"152\" height=\""
        << num(15.0 * static_cast<double>(n) + 6) << "\" fill=\"white\" fill-opacity=\"0.85\" stroke=\"#bbb\"/>\n";
    }
  }
  for (const auto& s : series_) legend(s.label, s.colour, s.dash, s.width);
  for (const auto& h : hlines_) legend(h.label, h.colour, h.dash, 1.2);
  for (const auto& c : circles_) legend(c.label, c.colour, "", 4.0);
  o << "</g>\n";
  return o.str();
}

void Figure::note(double x, double y, const std::string& text, double size) {
  std::ostringstream o;
  o << "<text x=\"" << num(x) << "\" y=\"" << num(y) << "\" font-family=\"sans-serif\" font-size=\"" << size
    << "\" fill=\"#444\">" << escape(text) << "</text>\n";
  body_ += o.str();
}

void Figure::save(const std::filesystem::path& file) const {
  std::ofstream out(file, std::ios::binary);
  out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << num(w_)
      << "\" height=\"" << num(h_) << "\" viewBox=\"0 0 " << num(w_) << " " << num(h_) << "\">\n"
      << "<rect width=\"100%\" height=\"100%\" fill=\"#fafafa\"/>\n";
  if (!title_.empty()) {
    out << "<text x=\"" << num(w_ / 2) << "\" y=\"22\" text-anchor=\"middle\" font-family=\"sans-serif\" "
        << "font-size=\"15\" font-weight=\"bold\">" << escape(title_) << "</text>\n";
  }
  out << body_ << "</svg>\n";
  if (!out) throw std::runtime_error(file.string() + ": cannot write");
}

}  // namespace telemill::plot
