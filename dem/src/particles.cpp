#include "demcal/dem/particles.hpp"

#include <algorithm>
#include <numbers>

namespace demcal::dem {

double sphere_volume(double r) {
  return 4.0 / 3.0 * std::numbers::pi * r * r * r;
}

double solid_sphere_inverse_inertia(double m, double r) {
  return 1.0 / (0.4 * m * r * r);
}

void Particles::add(double px, double py, double pz, double r, double density) {
  x.push_back(px);
  y.push_back(py);
  z.push_back(pz);
  vx.push_back(0.0);
  vy.push_back(0.0);
  vz.push_back(0.0);
  fx.push_back(0.0);
  fy.push_back(0.0);
  fz.push_back(0.0);
  radius.push_back(r);
  const double m = density * sphere_volume(r);
  mass.push_back(m);
  inv_mass.push_back(1.0 / m);
  if (rotating_) {
    for (auto* a : rotational_arrays()) {
      a->push_back(0.0);
    }
    inv_inertia.back() = solid_sphere_inverse_inertia(m, r);
  }
}

void Particles::enable_rotation() {
  if (rotating_) {
    return;
  }
  rotating_ = true;
  const std::size_t n = size();
  for (auto* a : rotational_arrays()) {
    a->assign(n, 0.0);
  }
  for (std::size_t i = 0; i < n; ++i) {
    inv_inertia[i] = solid_sphere_inverse_inertia(mass[i], radius[i]);
  }
}

void Particles::clear_forces() {
  for (auto* a : {&fx, &fy, &fz, &tx, &ty, &tz}) {
    std::fill(a->begin(), a->end(), 0.0);
  }
}

void Particles::kick_rotation(double h) {
  for (std::size_t i = 0; i < wx.size(); ++i) {
    const double c = h * inv_inertia[i];
    wx[i] += c * tx[i];
    wy[i] += c * ty[i];
    wz[i] += c * tz[i];
  }
}

void Particles::permute(const std::vector<std::size_t>& order) {
  auto apply = [&order](std::vector<double>& a) {
    std::vector<double> b(a.size());
    for (std::size_t k = 0; k < order.size(); ++k) {
      b[k] = a[order[k]];
    }
    a.swap(b);
  };
  for (auto* a : arrays()) {
    apply(*a);
  }
  if (rotating_) {
    for (auto* a : rotational_arrays()) {
      apply(*a);
    }
  }
}

}  // namespace demcal::dem
