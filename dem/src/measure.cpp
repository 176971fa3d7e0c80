#include "demcal/dem/measure.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "demcal/dem/contact_laws.hpp"
#include "demcal/dem/contact_loop.hpp"

namespace demcal::dem {

double deviatoric_invariant(const Mat3& a) {
  const double dxy = a(0, 0) - a(1, 1);
  const double dyz = a(1, 1) - a(2, 2);
  const double dzx = a(2, 2) - a(0, 0);
  const double oxy = 0.5 * (a(0, 1) + a(1, 0));
  const double oyz = 0.5 * (a(1, 2) + a(2, 1));
  const double ozx = 0.5 * (a(2, 0) + a(0, 2));
  return std::sqrt(0.5 * (dxy * dxy + dyz * dyz + dzx * dzx) +
                   3.0 * (oxy * oxy + oyz * oyz + ozx * ozx));
}

double deviatoric_invariant_diagonal(const Vec3& d) {
  Mat3 a = Mat3::Zero();
  a.diagonal() = d;
  return deviatoric_invariant(a);
}

double solid_volume(const Particles& p) {
  // Summed in sorted order: the result does not depend on the particle order.
  std::vector<double> v(p.radius.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    v[i] = sphere_volume(p.radius[i]);
  }
  std::sort(v.begin(), v.end());
  double sum = 0.0;
  for (double x : v) {
    sum += x;
  }
  return sum;
}

double volume_fraction(const Particles& p, const PeriodicCell& cell) {
  return solid_volume(p) / cell.volume();
}

double kinetic_energy(const Particles& p) {
  double e = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    e += 0.5 * p.mass[i] * (p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i] + p.vz[i] * p.vz[i]);
  }
  return e;
}

namespace {

Mat3 kinetic_stress_sum(const Particles& p) {
  Mat3 s = Mat3::Zero();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vec3 v(p.vx[i], p.vy[i], p.vz[i]);
    s += p.mass[i] * v * v.transpose();
  }
  return s;
}

// The recursive variant of the rattler rule: particles with fewer than kRattlerContacts contacts
// are removed repeatedly, each removal lowering its partners' counts.
std::size_t recursive_rattlers(std::vector<std::uint32_t> count,
                               const std::vector<std::pair<std::uint32_t, std::uint32_t>>& pairs) {
  const std::size_t n = count.size();
  std::vector<std::uint32_t> start(n + 1, 0), adj(2 * pairs.size());
  for (const auto& [i, j] : pairs) {
    ++start[i + 1];
    ++start[j + 1];
  }
  for (std::size_t i = 0; i < n; ++i) {
    start[i + 1] += start[i];
  }
  {
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (const auto& [i, j] : pairs) {
      adj[fill[i]++] = j;
      adj[fill[j]++] = i;
    }
  }
  std::vector<char> removed(n, 0);
  std::vector<std::uint32_t> stack;
  for (std::uint32_t i = 0; i < n; ++i) {
    if (count[i] < kRattlerContacts) {
      removed[i] = 1;
      stack.push_back(i);
    }
  }
  std::size_t total = stack.size();
  while (!stack.empty()) {
    const std::uint32_t i = stack.back();
    stack.pop_back();
    for (std::uint32_t k = start[i]; k < start[i + 1]; ++k) {
      const std::uint32_t j = adj[k];
      if (removed[j]) {
        continue;
      }
      if (--count[j] < kRattlerContacts) {
        removed[j] = 1;
        stack.push_back(j);
        ++total;
      }
    }
  }
  return total;
}

ContactStatistics summarize(std::vector<std::uint32_t> count,
                            const std::vector<std::pair<std::uint32_t, std::uint32_t>>& pairs) {
  ContactStatistics st;
  st.contacts = pairs.size();
  for (std::uint32_t c : count) {
    st.M += c;
    if (c >= kRattlerContacts) {
      ++st.N4;
      st.M4 += c;
    }
  }
  st.rattlers_recursive = recursive_rattlers(count, pairs);
  st.per_particle = std::move(count);
  return st;
}

// The sums over the contacts of a state that measure() reduces.
struct ContactSums {
  std::vector<std::uint32_t> count;                            // C_i
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;  // (i, j) of each contact
  Mat3 force_branch = Mat3::Zero();                            // sum f (x) d
  Mat3 fabric = Mat3::Zero();                                  // sum (V_i + V_j) n (x) n
  double elastic = 0.0;                                        // sum of the spring energies
  double overlap_sum = 0.0, overlap_max = 0.0;

  // What does not depend on the law: the counts, the fabric and the overlaps.
  void add_geometry(const Particles& p, const Contact& c, const Mat3& nn) {
    fabric += (sphere_volume(p.radius[c.i]) + sphere_volume(p.radius[c.j])) * nn;
    overlap_sum += c.overlap;
    overlap_max = std::max(overlap_max, c.overlap);
    ++count[c.i];
    ++count[c.j];
    pairs.emplace_back(c.i, c.j);
  }
};

// One pass over the contacts: the frictional model's law for the present state (dt = 0, the
// history left alone), or the frictionless linear law.
ContactSums contact_sums(const System& s) {
  const Particles& p = s.particles();
  const PeriodicCell& cell = s.cell();
  ContactSums sums;
  sums.count.assign(p.size(), 0);
  if (s.options().frictional()) {
    with_contact_law(s.material(), s.contact_model(), [&](const auto& fl) {
      for_each_frictional_contact(p, cell, s.neighbor_list(), fl, s.contact_history(), 0.0,
                                  [&](const Contact& c, const ContactOutput& out) {
                                    const Vec3 nrm(c.nx, c.ny, c.nz);
                                    sums.force_branch += out.force * (c.distance * nrm).transpose();
                                    sums.elastic += out.spring_energy;
                                    sums.add_geometry(p, c, nrm * nrm.transpose());
                                  });
    });
    return sums;
  }
  const LinearSpringDashpot law(s.material());
  const double k = s.material().stiffness;
  for_each_contact(p, cell, s.neighbor_list(), [&](const Contact& c) {
    const double f = law(c.overlap, c.overlap_rate);
    const Vec3 nrm(c.nx, c.ny, c.nz);
    const Mat3 nn = nrm * nrm.transpose();
    sums.force_branch += (f * c.distance) * nn;
    sums.elastic += 0.5 * k * c.overlap * c.overlap;
    sums.add_geometry(p, c, nn);
  });
  return sums;
}

// The box: time, lengths, volume fraction and strains.
void measure_box(const System& s, Measurements& m) {
  const PeriodicCell& cell = s.cell();
  m.time = s.time();
  m.step = s.steps();
  m.lengths = cell.lengths();
  m.volume = cell.volume();
  m.nu = volume_fraction(s.particles(), cell);
  m.strain = cell.log_strain();
  m.eps_v = m.strain.sum();
  m.eps_dev = deviatoric_invariant_diagonal(m.strain);
}

// The stress tensor and its invariants (needs m.volume).
void measure_stress(const System& s, const ContactSums& sums, Measurements& m) {
  m.stress.contact = sums.force_branch / m.volume;
  m.stress.kinetic = kinetic_stress_sum(s.particles()) / m.volume;
  const Mat3 sigma = m.stress.total();
  m.pressure = sigma.trace() / 3.0;
  m.p_star = 2.0 * s.r_mean() / (3.0 * s.material().stiffness) * sigma.trace();
  m.sigma_dev = deviatoric_invariant(sigma);
  m.stress_ratio = m.pressure > 0.0 ? m.sigma_dev / m.pressure : 0.0;
}

// Coordination, rattlers (kRattlerContacts) and the corrected coordination of n particles.
void measure_coordination(const ContactStatistics& st, std::size_t n, Measurements& m) {
  const double dn = static_cast<double>(n);
  m.contacts = st.contacts;
  m.N4 = st.N4;
  m.M4 = st.M4;
  m.coordination = static_cast<double>(st.M) / dn;
  m.C_star = st.N4 ? static_cast<double>(st.M4) / static_cast<double>(st.N4) : 0.0;
  m.phi_r = static_cast<double>(n - st.N4) / dn;
  m.C = static_cast<double>(st.M4) / dn;
  m.phi_r_recursive = static_cast<double>(st.rattlers_recursive) / dn;
}

// The fabric tensor and its invariants (needs m.volume).
void measure_fabric(const ContactSums& sums, Measurements& m) {
  m.fabric = sums.fabric / m.volume;
  m.fabric_trace = m.fabric.trace();
  m.fabric_dev = deviatoric_invariant(m.fabric);
  m.fabric_ratio = m.fabric_trace > 0.0 ? m.fabric_dev / m.fabric_trace : 0.0;
}

// Energies, sliding and overlaps (needs m.contacts).
void measure_energies(const System& s, const ContactSums& sums, Measurements& m) {
  const Particles& p = s.particles();
  m.kinetic_energy = kinetic_energy(p);
  m.elastic_energy = sums.elastic;
  m.rotational_kinetic_energy = rotational_kinetic_energy(p);
  m.sliding_contacts = s.sliding_contacts();
  m.sliding_fraction =
      m.contacts ? static_cast<double>(m.sliding_contacts) / static_cast<double>(m.contacts) : 0.0;
  m.mean_overlap =
      m.contacts ? sums.overlap_sum / static_cast<double>(m.contacts) / s.r_mean() : 0.0;
  m.max_overlap = sums.overlap_max / s.r_mean();
}

}  // namespace

Measurements measure(const System& s) {
  Measurements m;
  measure_box(s, m);
  ContactSums sums = contact_sums(s);
  measure_stress(s, sums, m);
  measure_coordination(summarize(std::move(sums.count), sums.pairs), s.particles().size(), m);
  measure_fabric(sums, m);
  measure_energies(s, sums, m);
  return m;
}

double kinetic_ratio(const Measurements& m) {
  return m.elastic_energy > 0.0 ? m.total_kinetic_energy() / m.elastic_energy : 0.0;
}

StressTensor stress_tensor(const System& s) {
  return measure(s).stress;
}

Mat3 fabric_tensor(const System& s) {
  return measure(s).fabric;
}

double elastic_energy(const System& s) {
  return measure(s).elastic_energy;
}

double rotational_kinetic_energy(const Particles& p) {
  double e = 0.0;
  for (std::size_t i = 0; i < p.wx.size(); ++i) {
    e += 0.5 / p.inv_inertia[i] * (p.wx[i] * p.wx[i] + p.wy[i] * p.wy[i] + p.wz[i] * p.wz[i]);
  }
  return e;
}

double sliding_fraction(const System& s) {
  return measure(s).sliding_fraction;
}

Mat3 antisymmetric_stress(const System& s) {
  return measure(s).stress.antisymmetric();
}

ContactStatistics contact_statistics(const System& s) {
  std::vector<std::uint32_t> count(s.particles().size(), 0);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
  for_each_contact(s.particles(), s.cell(), s.neighbor_list(), [&](const Contact& c) {
    ++count[c.i];
    ++count[c.j];
    pairs.emplace_back(c.i, c.j);
  });
  return summarize(std::move(count), pairs);
}

}  // namespace demcal::dem
