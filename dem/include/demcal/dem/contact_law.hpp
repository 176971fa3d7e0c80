#pragma once
// Contact-law evaluators: the one place where a law is written. A law is a small value type that
// the force kernel (dem/src/kernels.cpp, a template over the law), the generic contact loop's
// visitors (measure(), the tests) and the protocols call inline, so the engine's forces, the
// measured stress and the tests' references evaluate the same expression.
//
// What a law declares, so that the loop around it knows what to carry and to produce (the same
// declarations as the frictional laws of contact_laws.hpp):
//   - kHistory: how many doubles of per-contact state it keeps from step to step (0 for none). A
//     law with history gets kHistory doubles per listed pair (ContactHistory,
//     contact_history.hpp), which the loop owns and moves with its pair across list rebuilds and
//     spatial sorts.
//   - kTorques: whether it produces torques (then the particles carry rotational degrees of
//     freedom and the loop adds the torques too).
//   - normal_force(overlap, overlap_rate): for a law with neither, the normal force magnitude
//     (positive = repulsive) of a pair with overlap > 0; the loop multiplies it by the unit normal.
// The loop owns the list, the threads and the vector code: a law sees one pair at a time and
// must be branch-free where the kernel vectorises it (selects, no calls that do not inline).
#include <concepts>

#include "demcal/dem/material.hpp"

namespace demcal::dem {

// Linear normal spring-dashpot (docs/theory.md, "Contact law and integration"):
// f_n = k delta + gamma d(delta)/dt along the unit normal, optionally clipped at zero so that
// the dashpot never pulls particles together.
struct LinearSpringDashpot {
  static constexpr int kHistory = 0;
  static constexpr bool kTorques = false;

  double k;
  double gamma;
  bool clip;

  LinearSpringDashpot(double stiffness, double damping, bool clip_attraction)
      : k(stiffness), gamma(damping), clip(clip_attraction) {}
  explicit LinearSpringDashpot(const Material& m)
      : LinearSpringDashpot(m.stiffness, m.damping, m.clip_attraction) {}

  // Normal force magnitude (positive = repulsive) for overlap > 0 and overlap rate d(delta)/dt.
  [[nodiscard, gnu::always_inline]] double normal_force(double overlap, double overlap_rate) const {
    const double f = k * overlap + gamma * overlap_rate;
    return (clip && f < 0.0) ? 0.0 : f;
  }
  // The same, for the contact loop's visitors.
  [[nodiscard, gnu::always_inline]] double operator()(double overlap, double overlap_rate) const {
    return normal_force(overlap, overlap_rate);
  }
};

// A law the frictionless kernel can evaluate: no per-contact history, no torques, a normal force
// from overlap and overlap rate.
template <class Law>
concept CentralContactLaw =
    Law::kHistory == 0 && !Law::kTorques && requires(const Law& law, double overlap, double rate) {
  { law.normal_force(overlap, rate) } -> std::same_as<double>;
};

static_assert(CentralContactLaw<LinearSpringDashpot>);

}  // namespace demcal::dem
