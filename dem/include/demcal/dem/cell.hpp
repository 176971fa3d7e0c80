#pragma once
// The periodic, rectangular, strain-controlled triaxial cell.
//
// Box lengths L = (Lx, Ly, Lz). Each axis has an explicit control mode; today the only mode is a
// prescribed true strain rate d(ln L_k)/dt (positive = extension, as in the cell's own frame; the
// protocol layer converts the paper's compression-positive mode vectors). A stress-target mode can
// be added later as another enumerator; no value is a magic "uncontrolled" marker.
#include <array>
#include <string>

#include "demcal/dem/types.hpp"

namespace demcal::dem {

enum class AxisMode {
  kStrainRate,  // d(ln L_k)/dt = value, held constant over the step
};

struct AxisControl {
  AxisMode mode = AxisMode::kStrainRate;
  double value = 0.0;  // for kStrainRate: true strain rate in 1/time, positive = extension
};

// Minimum image of one component d of a difference of two wrapped coordinates (|d| < l), with
// half = l / 2. Same result as d - l * nearbyint(d / l) for such d, without the rounding call;
// written as two selects so that it vectorises in the engine's SIMD loops. A select around a
// subtraction vectorises with AVX-512's masks, and on AVX2 and SSE2 only without trapping maths
// (a masked-off lane must not raise an exception): kernels.cpp is compiled with
// -fno-trapping-math for that (dem/CMakeLists.txt).
inline double minimum_image_1d(double d, double l, double half) {
  d = d > half ? d - l : d;
  return d < -half ? d + l : d;
}

class PeriodicCell {
 public:
  PeriodicCell() = default;
  // A cell with the given lengths; they are also the reference lengths of the log strains.
  explicit PeriodicCell(const Vec3& lengths);

  [[nodiscard]] const Vec3& lengths() const { return lengths_; }
  [[nodiscard]] const Vec3& reference_lengths() const { return reference_; }
  [[nodiscard]] double volume() const { return lengths_.prod(); }

  // Resets the strain origin to the current lengths.
  void set_reference_to_current() { reference_ = lengths_; }
  void set_reference_lengths(const Vec3& reference) { reference_ = reference; }
  void set_lengths(const Vec3& lengths) { lengths_ = lengths; }

  [[nodiscard]] const std::array<AxisControl, 3>& control() const { return control_; }
  void set_control(int axis, AxisControl c) { control_.at(static_cast<std::size_t>(axis)) = c; }
  // Sets all three axes to strain-rate control with the given rates (positive = extension).
  void set_strain_rates(const Vec3& rates);
  // The current strain-rate tensor diagonal d(ln L)/dt.
  [[nodiscard]] Vec3 strain_rates() const;

  // Advances the box by dt: L_k *= exp(rate_k dt). Returns the per-axis stretch factors, which the
  // caller applies to particle positions (affine motion).
  Vec3 advance(double dt);

  // True (logarithmic) strains eps_k = ln(L_k / L_ref,k); positive = extension.
  [[nodiscard]] Vec3 log_strain() const;

  // Minimum-image separation vector of a lab-frame difference (correct for any box shape as long
  // as the true separation is below half the box length on each axis).
  [[nodiscard]] Vec3 minimum_image(const Vec3& d) const;

  // Wraps a coordinate into [0, L_k).
  [[nodiscard]] double wrap(double x, int axis) const;

  bool is_valid(std::string* error) const;

 private:
  Vec3 lengths_{1.0, 1.0, 1.0};
  Vec3 reference_{1.0, 1.0, 1.0};
  std::array<AxisControl, 3> control_{};
};

}  // namespace demcal::dem
