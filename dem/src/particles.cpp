#include "demcal/dem/particles.hpp"

#include <algorithm>
#include <numbers>

namespace demcal::dem {

double sphere_volume(double r) {
  return 4.0 / 3.0 * std::numbers::pi * r * r * r;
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
}

void Particles::clear_forces() {
  std::fill(fx.begin(), fx.end(), 0.0);
  std::fill(fy.begin(), fy.end(), 0.0);
  std::fill(fz.begin(), fz.end(), 0.0);
}

void Particles::permute(const std::vector<std::size_t>& order) {
  auto apply = [&order](std::vector<double>& a) {
    std::vector<double> b(a.size());
    for (std::size_t k = 0; k < order.size(); ++k) b[k] = a[order[k]];
    a.swap(b);
  };
  for (auto* a : arrays()) apply(*a);
}

}  // namespace demcal::dem
