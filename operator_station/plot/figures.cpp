#include "telemill/plot/figures.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "telemill/plot/csv_table.hpp"
#include "telemill/plot/svg.hpp"

namespace telemill::plot {
namespace {

constexpr const char* kGrip = "#1f77b4";
constexpr const char* kTool = "#d62728";
constexpr const char* kMachine = "#2ca02c";

nlohmann::json load_meta(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error(file.string() + ": cannot open (a recording has meta.json)");
  try {
    return nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw std::runtime_error(file.string() + ": not valid JSON: " + e.what());
  }
}

double meta_num(const nlohmann::json& m, const char* key, double fallback) {
  return m.contains(key) && m[key].is_number() ? m[key].get<double>() : fallback;
}

std::vector<std::pair<double, double>> intervals(const std::vector<double>& t, const std::vector<double>& flags,
                                                 std::uint32_t bit) {
  std::vector<std::pair<double, double>> out;
  for (std::size_t i = 0; i < t.size(); ++i) {
    const auto f = static_cast<std::uint32_t>(std::isfinite(flags[i]) ? flags[i] : 0.0);
    if ((f & bit) == 0) continue;
    const double t1 = i + 1 < t.size() ? t[i + 1] : t[i];
    if (!out.empty() && std::abs(out.back().second - t[i]) < 1e-12) {
      out.back().second = t1;
    } else {
      out.emplace_back(t[i], t1);
    }
  }
  return out;
}

std::string fixed(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

std::vector<double> since(const std::vector<double>& t, double t0) {
  std::vector<double> out(t.size());
  for (std::size_t i = 0; i < t.size(); ++i) out[i] = t[i] - t0;
  return out;
}

bool any_finite(const std::vector<double>& v) {
  for (double x : v) {
    if (std::isfinite(x)) return true;
  }
  return false;
}

}  // namespace

std::vector<std::filesystem::path> make_figures(const std::filesystem::path& rec,
                                                const std::filesystem::path& out_dir) {
  const CsvTable h = CsvTable::load(rec / "haptic.csv");
  const CsvTable a = CsvTable::load(rec / "analysis.csv");
  const nlohmann::json meta = load_meta(rec / "meta.json");
  if (h.rows() < 2 || a.rows() < 2) throw std::runtime_error(rec.string() + ": recording has fewer than two samples");
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) throw std::runtime_error(out_dir.string() + ": cannot create: " + ec.message());
  std::vector<std::filesystem::path> written;
  const nlohmann::json scene = meta.value("scene", nlohmann::json::object());
  const std::string what = meta.value("task", std::string("run")) + " on " + scene.value("name", std::string("?")) +
                           ", " + meta.value("machine", std::string("?")) + ", " +
                           meta.value("contact", std::string("?"));

  // ---- Fig. 6-1: X-Z trajectories ----
  {
    Chart c("Haptic point and virtual tool, X-Z (" + what + ")", "X, machine space (mm)", "Z (mm)");
    c.equal_aspect(true);
    if (scene.value("has_sphere", false)) {
      const auto ctr = scene["sphere_centre_M"];
      c.circle(ctr[0].get<double>(), ctr[2].get<double>(), scene["sphere_radius_mm"].get<double>(), "#a0522d",
               "sphere bump (part)");
    }
    if (scene.value("has_wall", false)) {
      const auto lo = scene["wall_min_M"], hi = scene["wall_max_M"];
      Series w;
      const double x0 = lo[0].get<double>(), x1 = hi[0].get<double>(), z0 = lo[2].get<double>(),
                   z1 = hi[2].get<double>();
      w.x = {x0, x1, x1, x0, x0};
      w.y = {z0, z0, z1, z1, z0};
      w.colour = "#a0522d";
      w.width = 2.0;
      w.label = "thin wall (part)";
      c.add(std::move(w));
    }
    if (scene.contains("plane_z_mm")) c.hline(scene["plane_z_mm"].get<double>(), "#777", "6,3", "protection plane");
    Series g;
    g.x = h.col("grip_M_x_mm");
    g.y = h.col("grip_M_z_mm");
    decimate(g.x, g.y, 6000);
    g.colour = kGrip;
    g.width = 1.3;
    g.dash = "2,2";
    g.label = "haptic point (1 kHz)";
    c.add(std::move(g));
    Series t;
    t.x = a.col("tool_M_x_mm");
    t.y = a.col("tool_M_z_mm");
    t.colour = kTool;
    t.width = 2.0;
    t.label = "virtual tool";
    c.add(std::move(t));
    if (a.has("machine_M_x_mm") && any_finite(a.col("machine_M_x_mm"))) {
      Series m;
      m.x = a.col("machine_M_x_mm");
      m.y = a.col("machine_M_z_mm");
      m.colour = kMachine;
      m.width = 1.5;
      m.dash = "8,4";
      m.label = "machine reported";
      c.add(std::move(m));
    }
    Figure f(1000, 560);
    f.place(c, 0, 0, 1000, 540);
    f.note(10, 552, "Tool tip (lowest point of the cutter). Thesis Fig. 6-1 shows the same view in haptic-space mm.");
    written.push_back(out_dir / "trajectory_xz.svg");
    f.save(written.back());
  }

  // ---- force and limiter flags over time ----
  {
    // Time from the run's start: a real-time recording stamps CLOCK_MONOTONIC
    // (seconds since boot), which means nothing on a plot.
    const double t_start = std::min(h.col("t_s").front(), a.col("t_s").front());
    const std::vector<double> t = since(h.col("t_s"), t_start);
    const auto& fx = h.col("f_H_x_n");
    const auto& fy = h.col("f_H_y_n");
    const auto& fz = h.col("f_H_z_n");
    Series mag, sx, sz;
    for (std::size_t i = 0; i < t.size(); ++i) {
      mag.x.push_back(t[i]);
      mag.y.push_back(std::sqrt(fx[i] * fx[i] + fy[i] * fy[i] + fz[i] * fz[i]));
    }
    sx.x = t;
    sx.y = fx;
    sz.x = t;
    sz.y = fz;
    decimate(mag.x, mag.y, 5000);
    decimate(sx.x, sx.y, 5000);
    decimate(sz.x, sz.y, 5000);
    mag.colour = "#222";
    mag.width = 1.6;
    mag.label = "|F| on the grip";
    sx.colour = "#1f77b4";
    sx.width = 1.0;
    sx.label = "F_x";
    sz.colour = "#ff7f0e";
    sz.width = 1.0;
    sz.label = "F_z";
    Chart fc("Coupling force (" + what + ")", "time since the run's start (s)", "force (N)");
    fc.add(std::move(mag));
    fc.add(std::move(sx));
    fc.add(std::move(sz));
    const double fmax = meta_num(meta, "device_max_force_n", std::numeric_limits<double>::quiet_NaN());
    if (std::isfinite(fmax)) fc.hline(fmax, "#d62728", "6,3", "device force limit");
    const double t_end = t.back();
    fc.x_range(t.front(), t_end);

    const std::vector<double> ta = since(a.col("t_s"), t_start);
    const auto& fl = a.col("flags");
    std::vector<Band> rows = {
        {"speed limited", "#1f77b4", intervals(ta, fl, 1u << 0)},
        {"accel limited", "#9467bd", intervals(ta, fl, 1u << 1)},
        {"collision", "#d62728", intervals(ta, fl, 1u << 2)},
        {"envelope", "#8c564b", intervals(ta, fl, 1u << 3)},
        {"braking", "#ff7f0e", intervals(ta, fl, 1u << 4)},
        {"held", "#7f7f7f", intervals(ta, fl, 1u << 5)},
        {"force saturated", "#222", intervals(t, h.col("saturated"), 1u)},
        {"device fault", "#e377c2", intervals(t, h.col("fault"), 1u)},
    };
    Chart bc("Limiter flags (analysis loop) and force state (haptic loop)", "time since the run's start (s)", "");
    bc.bands(std::move(rows));
    bc.x_range(t.front(), t_end);
    Figure f(1000, 700);
    f.place(fc, 0, 0, 1000, 400);
    f.place(bc, 0, 400, 1000, 300);
    written.push_back(out_dir / "force_flags.svg");
    f.save(written.back());
  }

  // ---- Fig. 6-2: sampling at the haptic rate vs 100 Hz ----
  {
    const auto& x = h.col("grip_M_x_mm");
    const auto& y = h.col("grip_M_y_mm");
    const auto& z = h.col("grip_M_z_mm");
    const auto& th = h.col("t_s");
    const double rate = meta_num(meta, "haptic_rate_hz", 1000.0);
    // Near the top of the bump: within 7 % of its radius of the top in plan,
    // and no higher than 10 % of the radius above it (touching or pressing).
    // The first such stretch; a run that never gets there shows the middle
    // 2 % of the run instead, and says so.
    std::size_t i0 = 0, i1 = 0;
    bool at_top = false;
    if (scene.value("has_sphere", false)) {
      const auto ctr = scene["sphere_centre_M"];
      const double cx = ctr[0].get<double>(), cy = ctr[1].get<double>(), cz = ctr[2].get<double>();
      const double r = scene["sphere_radius_mm"].get<double>();
      auto near_top = [&](std::size_t i) {
        return std::hypot(x[i] - cx, y[i] - cy) <= 0.07 * r && z[i] <= cz + 1.1 * r;
      };
      std::size_t i = 0;
      while (i < x.size() && !near_top(i)) ++i;
      std::size_t j = i;
      while (j < x.size() && near_top(j)) ++j;
      if (j - i >= 20) {
        i0 = i;
        i1 = j - 1;
        at_top = true;
      }
    }
    if (!at_top) {
      i0 = x.size() * 49 / 100;
      i1 = std::max(i0, x.size() * 51 / 100 - 1);
    }
    const auto k = static_cast<std::size_t>(std::max(1.0, std::round(rate / 100.0)));
    Series fast, slow;
    for (std::size_t i = i0; i <= i1; ++i) {
      fast.x.push_back(x[i]);
      fast.y.push_back(z[i]);
      if (i % k == 0) {
        slow.x.push_back(x[i]);
        slow.y.push_back(z[i]);
      }
    }
    fast.colour = kGrip;
    fast.width = 1.4;
    fast.label = std::to_string(static_cast<int>(rate)) + " Hz (haptic loop)";
    slow.colour = "#d62728";
    slow.width = 1.2;
    slow.dash = "5,3";
    slow.markers = true;
    slow.label = "100 Hz";
    const double t_start = th.front();
    std::string where = "near the top of the bump";
    if (!at_top) {
      where = "mid-run (" + fixed(th[i0] - t_start) + " to " + fixed(th[i1] - t_start) + " s" +
              (scene.value("has_sphere", false) ? "; the run never reached the top of the bump)" : ")");
    }
    Chart c("Haptic point " + where + " at " + std::to_string(static_cast<int>(rate)) + " Hz and 100 Hz",
            "X, machine space (mm)", "Z (mm)");
    c.add(std::move(fast));
    c.add(std::move(slow));
    Figure f(1000, 520);
    f.place(c, 0, 0, 1000, 500);
    f.note(10, 512, "Sampling at 100 Hz low-passes the grip's fine motion (thesis Fig. 6-2, §6.3). " + what + ".");
    written.push_back(out_dir / "sampling.svg");
    f.save(written.back());
  }
  return written;
}

}  // namespace telemill::plot
