// bench_frictional_jamming [options] [MU...]: the jamming point of frictional spheres against
// the friction coefficient (run by hand, not in CI; docs/benchmarks.md, "Frictional jamming").
//
// For each MU (default 0, 0.1, 0.3, 0.5, 1): the benchmarks' polydisperse gas (N = 2000 by
// default, <r> = 1 mm, w = 3, nu = 0.3, seed 1: the size distribution of examples/quick.toml)
// with the default material and the contact model tangential linear_history (k_t = 2/7 k,
// gamma_t = gamma / 2, friction MU), no rolling or twisting (MU = 0: the frictionless engine,
// the same forces since the Coulomb limit 0 zeroes f_t).
//  1. Quick isotropic compression (volumetric rate 2e-3 / t_c, t_c the contact time of the
//     smallest pair) to nu = --fast-to.
//  2. Compression at the volumetric rate --rate / t_c. Whenever the springs' pressure p* (below)
//     passes 100 --p-star (afterwards at most once per 0.002 in nu), the cell stops for --relax
//     steps: a flowing packing loses its pressure (that of the collisions the compression
//     drives), a jammed one keeps p* above --p-star, and ends this stage.
//  3. Decompression at the volumetric rate --decompress-rate / t_c, sampled every --every steps,
//     until p* falls below --p-star. The jamming point is the last sample at or above it.
// p* = 2<r>/(3k) tr sigma_spring, tr sigma_spring = (1/V) sum k delta |d| over the contacts: the
// dashpots' part of the contact stress vanishes with the rate, not with the contact forces.
// Printed per MU: nu_J; the contacts per non-rattler at that sample under two rattler rules,
// fewer than 4 contacts (d + 1: a frictionless sphere needs 4 normal forces, not all in one
// hemisphere, to balance) and fewer than 2 (a frictional sphere balances forces and torques with
// 2 contacts whose forces lie along the chord between them; with 1 it carries no force), each
// applied recursively, with the rattler fractions; the rates as rate * t_c and as inertial
// numbers I = rate_v 2<r> sqrt(rho / P) at the threshold's P; the state after the last
// relaxation (nu, p*, contacts per non-rattler under both rules); the relaxation checks, the
// steps and the wall time.
//
// Options: --n N (2000), --rate R (2e-5), --decompress-rate R (2e-6), --p-star P (1e-5),
// --relax S (100000), --fast-to NU (0.5), --every S (500), --trace (every sample: nu, p*, the
// contacts per particle, and per non-rattler under both rules).
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "demcal/dem/contact_loop.hpp"
#include "packings.hpp"

namespace {

using demcal::dem::System;
using demcal::dem::SystemOptions;

struct Options {
  std::size_t n = 2000;
  double rate = 2e-5;  // volumetric compression rate times t_c
  double p_star = 1e-5;
  double fast_to = 0.5;
  double decompress_rate = 2e-6;
  long every = 500;
  long relax = 100000;
  bool trace = false;
  std::vector<double> mu;
};

// The non-rattlers after removing, again and again, every particle with fewer than min_contacts
// contacts among those left: their mean number of contacts among themselves, and the fraction of
// rattlers.
struct Backbone {
  double coordination = 0.0;
  double rattler_fraction = 1.0;
};

Backbone backbone(std::size_t n, const std::vector<std::pair<std::uint32_t, std::uint32_t>>& pairs,
                  unsigned min_contacts) {
  std::vector<unsigned> count(n, 0);
  for (const auto& [i, j] : pairs) {
    ++count[i];
    ++count[j];
  }
  std::vector<std::uint32_t> start(n + 1, 0), partner(2 * pairs.size());
  for (std::size_t i = 0; i < n; ++i) start[i + 1] = start[i] + count[i];
  std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
  for (const auto& [i, j] : pairs) {
    partner[fill[i]++] = j;
    partner[fill[j]++] = i;
  }
  std::vector<bool> gone(n, false);
  std::vector<std::uint32_t> doomed;
  for (std::uint32_t i = 0; i < n; ++i) {
    if (count[i] < min_contacts) {
      gone[i] = true;
      doomed.push_back(i);
    }
  }
  while (!doomed.empty()) {
    const std::uint32_t i = doomed.back();
    doomed.pop_back();
    for (std::uint32_t k = start[i]; k < start[i + 1]; ++k) {
      const std::uint32_t j = partner[k];
      if (!gone[j] && --count[j] < min_contacts) {
        gone[j] = true;
        doomed.push_back(j);
      }
    }
  }
  std::size_t left = 0, contacts = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!gone[i]) {
      ++left;
      contacts += count[i];
    }
  }
  Backbone b;
  if (left > 0) {
    b.coordination = static_cast<double>(contacts) / static_cast<double>(left);
    b.rattler_fraction = static_cast<double>(n - left) / static_cast<double>(n);
  }
  return b;
}

struct Sample {
  long step;
  double nu, p_star, z_all;
  Backbone four, two;
};

// p* of the springs alone, 2<r>/(3k) tr sigma_spring with tr sigma_spring = (1/V) sum k delta
// |d|: the dashpots' part of the contact stress, gamma d(delta)/dt ~ gamma rate |d| per contact,
// does not vanish with the contact forces of a static packing but with the rate, and at the
// rates below it is of the size of the thresholds.
Sample sample(const System& s) {
  const auto m = demcal::dem::measure(s);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
  double overlap_times_distance = 0.0;
  demcal::dem::for_each_contact(s.particles(), s.cell(), s.neighbor_list(),
                                [&](const demcal::dem::Contact& c) {
                                  pairs.emplace_back(c.i, c.j);
                                  overlap_times_distance += c.overlap * c.distance;
                                });
  const std::size_t n = s.particles().size();
  const double p_spring = 2.0 * s.r_mean() / (3.0 * s.cell().volume()) * overlap_times_distance;
  return Sample{static_cast<long>(s.steps()), m.nu, p_spring, m.coordination, backbone(n, pairs, 4),
                backbone(n, pairs, 2)};
}

void print_trace(const char* phase, double mu, const Sample& x) {
  std::printf("trace mu=%g %s step=%ld nu=%.5f p_star=%.4g z=%.3f z4=%.3f z2=%.3f\n", mu, phase,
              x.step, x.nu, x.p_star, x.z_all, x.four.coordination, x.two.coordination);
}

void run_mu(const Options& o, double mu) {
  SystemOptions so;
  if (mu > 0.0) {
    so.contact.tangential = demcal::dem::TangentialLaw::kLinearHistory;
    so.contact.friction = mu;
  }
  const auto t0 = std::chrono::steady_clock::now();
  auto s = demcal::bench::make_gas(o.n, so);
  const double tc = demcal::dem::time_step_limits(s->material(), s->r_min()).contact_time_smallest;
  const double solid = demcal::dem::solid_volume(s->particles());
  const auto strain_rate = [&](double rate_tc) {
    s->mutable_cell().set_strain_rates(demcal::dem::Vec3::Constant(rate_tc / tc / 3.0));
  };
  strain_rate(-2e-3);
  while (solid / s->cell().volume() < o.fast_to) s->run(10);
  // Compression until the springs hold the pressure at rest: whenever p* passes 100 p*_J under
  // compression (from then on at most once per 0.002 in nu), the cell stops for --relax steps;
  // a packing that is still jammed after them keeps p* above the threshold, a flowing one loses
  // it (its pressure is that of the collisions the compression drives).
  double next_check = 0.0;
  long checks = 0;
  Sample relaxed{};
  for (;;) {
    strain_rate(-o.rate);
    s->run(o.every);
    const Sample x = sample(*s);
    if (o.trace) print_trace("compress", mu, x);
    if (x.nu > 0.8) throw std::runtime_error("no jammed state below nu = 0.8");
    if (x.p_star < 100.0 * o.p_star || x.nu < next_check) continue;
    strain_rate(0.0);
    s->run(o.relax);
    ++checks;
    relaxed = sample(*s);
    if (o.trace) print_trace("relaxed", mu, relaxed);
    if (relaxed.p_star > o.p_star) break;
    next_check = relaxed.nu + 0.002;
  }
  // Decompression at --decompress-rate until p* falls below the threshold: the jamming point is
  // the last sample at or above it.
  std::vector<Sample> samples{sample(*s)};
  while (samples.back().p_star >= o.p_star) {
    strain_rate(o.decompress_rate);
    s->run(o.every);
    samples.push_back(sample(*s));
    if (o.trace) print_trace("decompress", mu, samples.back());
  }
  const Sample& j = samples[samples.size() - 2];
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double k = s->material().stiffness;
  const double pressure = o.p_star * k / (2.0 * s->r_mean());  // p* = 2<r> P / k
  const auto inertial = [&](double rate_tc) {
    return demcal::dem::inertial_number(rate_tc / tc, s->r_mean(), s->material().density, pressure);
  };
  std::printf(
      "mu=%g nu_J=%.4f C_J(<4)=%.3f phi_r(<4)=%.3f C_J(<2)=%.3f phi_r(<2)=%.3f z_all=%.3f "
      "p_star=%.3g | relaxed nu=%.4f p_star=%.3g C(<4)=%.3f C(<2)=%.3f | rate_tc=%.3g I=%.3g "
      "decompress_tc=%.3g I_dec=%.3g checks=%ld steps=%ld seconds=%.1f dt=%.4g\n",
      mu, j.nu, j.four.coordination, j.four.rattler_fraction, j.two.coordination,
      j.two.rattler_fraction, j.z_all, j.p_star, relaxed.nu, relaxed.p_star,
      relaxed.four.coordination, relaxed.two.coordination, o.rate, inertial(o.rate),
      o.decompress_rate, inertial(o.decompress_rate), checks, static_cast<long>(s->steps()),
      seconds, s->dt());
  std::fflush(stdout);
}

bool number(const char* text, double* v) {
  char* end = nullptr;
  *v = std::strtod(text, &end);
  return end != text && *end == '\0' && std::isfinite(*v);
}

}  // namespace

int main(int argc, char** argv) try {
  Options o;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    double v = 0.0;
    if (arg == "--trace") {
      o.trace = true;
      continue;
    }
    const bool option = arg.rfind("--", 0) == 0;
    const char* value = option ? (a + 1 < argc ? argv[++a] : "") : argv[a];
    if (!number(value, &v)) {
      std::cerr << "bench_frictional_jamming: " << (option ? arg : std::string("MU")) << " '"
                << value << "': expected a number\n";
      return 2;
    }
    if (arg == "--n" && v >= 10 && v <= 1e7) {
      o.n = static_cast<std::size_t>(v);
    } else if (arg == "--rate" && v > 0.0) {
      o.rate = v;
    } else if (arg == "--p-star" && v > 0.0) {
      o.p_star = v;
    } else if (arg == "--fast-to" && v > 0.3 && v < 0.8) {
      o.fast_to = v;
    } else if (arg == "--decompress-rate" && v > 0.0) {
      o.decompress_rate = v;
    } else if (arg == "--relax" && v >= 1) {
      o.relax = static_cast<long>(v);
    } else if (arg == "--every" && v >= 1) {
      o.every = static_cast<long>(v);
    } else if (!option && v >= 0.0) {
      o.mu.push_back(v);
    } else {
      std::cerr << "bench_frictional_jamming: " << arg;
      if (option) std::cerr << ' ' << value;
      std::cerr << ": unknown option or value out of range (see the file's comment)\n";
      return 2;
    }
  }
  if (o.mu.empty()) o.mu = {0.0, 0.1, 0.3, 0.5, 1.0};
  for (double mu : o.mu) run_mu(o, mu);
  return 0;
} catch (const std::exception& e) {
  std::cerr << "bench_frictional_jamming: " << e.what() << '\n';
  return 1;
}
