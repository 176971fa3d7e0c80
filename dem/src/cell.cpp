#include "demcal/dem/cell.hpp"

#include <cmath>
#include <sstream>

namespace demcal::dem {

PeriodicCell::PeriodicCell(const Vec3& lengths) : lengths_(lengths), reference_(lengths) {}

void PeriodicCell::set_strain_rates(const Vec3& rates) {
  for (int k = 0; k < 3; ++k) {
    set_control(k, AxisControl{AxisMode::kStrainRate, rates[k]});
  }
}

Vec3 PeriodicCell::strain_rates() const {
  Vec3 r;
  for (int k = 0; k < 3; ++k) {
    const AxisControl& c = control_[static_cast<std::size_t>(k)];
    switch (c.mode) {
      case AxisMode::kStrainRate:
        r[k] = c.value;
        break;
    }
  }
  return r;
}

Vec3 PeriodicCell::advance(double dt) {
  const Vec3 rate = strain_rates();
  Vec3 stretch;
  for (int k = 0; k < 3; ++k) {
    stretch[k] = rate[k] == 0.0 ? 1.0 : std::exp(rate[k] * dt);
    lengths_[k] *= stretch[k];
  }
  return stretch;
}

Vec3 PeriodicCell::log_strain() const {
  return Vec3(std::log(lengths_.x() / reference_.x()), std::log(lengths_.y() / reference_.y()),
              std::log(lengths_.z() / reference_.z()));
}

Vec3 PeriodicCell::minimum_image(const Vec3& d) const {
  Vec3 m;
  for (int k = 0; k < 3; ++k) {
    m[k] = d[k] - lengths_[k] * std::nearbyint(d[k] / lengths_[k]);
  }
  return m;
}

double PeriodicCell::wrap(double x, int axis) const {
  const double l = lengths_[axis];
  double w = x - l * std::floor(x / l);
  if (w >= l) {
    w -= l;  // x / l rounding just below an integer
  }
  if (w < 0.0) {
    w = 0.0;
  }
  return w;
}

bool PeriodicCell::is_valid(std::string* error) const {
  for (int k = 0; k < 3; ++k) {
    if (!(std::isfinite(lengths_[k]) && lengths_[k] > 0.0) ||
        !(std::isfinite(reference_[k]) && reference_[k] > 0.0)) {
      if (error) {
        std::ostringstream os;
        os << "cell: box and reference lengths must be finite and positive (axis "
           << "xyz"[k] << ": L = " << lengths_[k] << ", L_ref = " << reference_[k] << ")";
        *error = os.str();
      }
      return false;
    }
    if (!std::isfinite(control_[static_cast<std::size_t>(k)].value)) {
      if (error) {
        *error = std::string("cell: strain rate of axis ") + "xyz"[k] + " is not finite";
      }
      return false;
    }
  }
  return true;
}

}  // namespace demcal::dem
