#pragma once
// The classical fourth-order Runge-Kutta integration the rate-law tests compare closed forms with.
#include <functional>

// One step of dy/de = g(e, y) from (e, y) to e + h.
inline double rk4_step(const std::function<double(double, double)>& g, double e, double y,
                       double h) {
  const double k1 = g(e, y);
  const double k2 = g(e + 0.5 * h, y + 0.5 * h * k1);
  const double k3 = g(e + 0.5 * h, y + 0.5 * h * k2);
  const double k4 = g(e + h, y + h * k3);
  return y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

// dy/de = g(e, y) from e = 0 (y = y0) to e_end in n equal steps.
inline double rk4(const std::function<double(double, double)>& g, double y0, double e_end, int n) {
  const double h = e_end / n;
  double y = y0;
  for (int i = 0; i < n; ++i) {
    y = rk4_step(g, i * h, y, h);
  }
  return y;
}
