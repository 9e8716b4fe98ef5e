#pragma once
// One servo period of a trapezoidal move of x toward a target: the speed
// stays within v_max, changes by at most a_max * dt per period, and is the
// fastest from which x can still stop at the target. It starts from any
// speed (also one away from the target) and lands exactly on the target
// rather than overshooting by a fraction of a period. Used for the backlash
// take-up and for the catch-up after a servo stall.

namespace telemill::machine_site {

void slew_toward(double target, double v_max, double a_max, double dt_s, double& x, double& v) noexcept;

}  // namespace telemill::machine_site
