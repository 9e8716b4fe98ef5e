#include "telemill/machine_site/slew.hpp"

#include <algorithm>
#include <cmath>

namespace telemill::machine_site {

void slew_toward(double target, double v_max, double a_max, double dt_s, double& x, double& v) noexcept {
  const double err = target - x;
  if (std::fabs(err) < 1e-12 && std::fabs(v) < 1e-12) {
    x = target;
    v = 0.0;
    return;
  }
  const double v_stop = std::sqrt(2.0 * a_max * std::fabs(err));
  const double v_want = std::copysign(std::min(v_max, v_stop), err);
  const double dv_max = a_max * dt_s;
  v += std::clamp(v_want - v, -dv_max, dv_max);
  double step = v * dt_s;
  if ((err > 0.0 && step >= err) || (err < 0.0 && step <= err)) {
    step = err;
    v = 0.0;
  }
  x += step;
}

}  // namespace telemill::machine_site
