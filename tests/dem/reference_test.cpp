// Reference configuration: a small dense packing with velocities and a deforming box, its forces
// and contact stress stored in tests/data/reference_forces.txt. A kernel change that moves any
// number beyond round-off fails here at once.
//
// The stored numbers have an independent check: the test recomputes them from the stored inputs
// with a naive all-pairs implementation of the contact law written here, not the engine's.
//
// Regenerate (only after a deliberate change of the contact law, and say so in the commit):
//   DEMCAL_REGENERATE_REFERENCE=1 build/release/tests/dem/test_dem --gtest_filter='Reference.*'
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "demcal/dem/generate.hpp"
#include "demcal/dem/measure.hpp"
#include "demcal/dem/system.hpp"

namespace demcal::dem {
namespace {

const char* kPath = DEMCAL_TEST_DATA_DIR "/reference_forces.txt";

struct Reference {
  Material material;
  Vec3 lengths, rates;
  Particles particles;  // inputs: positions, velocities, radii; forces = stored outputs
  Mat3 contact_stress;  // stored output
};

// The inputs: 60 spheres of a w = 3 gas squeezed affinely to nu = 0.75 (many overlaps), random
// fluctuation velocities, a deforming box so the affine part of the overlap rate counts.
Reference make_inputs() {
  GasOptions g;
  g.count = 60;
  g.seed = 2024;
  Gas gas = random_gas(g);
  const double squeeze = std::cbrt(0.3 / 0.75);
  Reference ref;
  ref.lengths = gas.cell.lengths() * squeeze;
  ref.rates = Vec3(-3.0, 1.0, 2.0);
  ref.material.clip_attraction = false;
  Random rng(99);
  Particles& p = gas.particles;
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.x[i] *= squeeze;
    p.y[i] *= squeeze;
    p.z[i] *= squeeze;
    p.vx[i] = rng.uniform(-0.01, 0.01);
    p.vy[i] = rng.uniform(-0.01, 0.01);
    p.vz[i] = rng.uniform(-0.01, 0.01);
  }
  ref.particles = std::move(p);
  return ref;
}

System engine(const Reference& ref) {
  SystemOptions o;
  o.material = ref.material;
  PeriodicCell cell(ref.lengths);
  cell.set_strain_rates(ref.rates);
  return System(ref.particles, cell, o);
}

void write(const Reference& ref, const System& s) {
  std::ofstream f(kPath);
  f << std::setprecision(17);
  f << "# demcal reference forces, format 1: see tests/dem/reference_test.cpp\n";
  const Material& m = ref.material;
  f << "material " << m.density << ' ' << m.stiffness << ' ' << m.damping << ' '
    << m.background_damping << ' ' << (m.clip_attraction ? 1 : 0) << '\n';
  f << "box " << ref.lengths.transpose() << '\n';
  f << "rates " << ref.rates.transpose() << '\n';
  const Particles& p = s.particles();
  f << "particles " << p.size() << '\n';
  for (std::size_t i = 0; i < p.size(); ++i)
    f << p.x[i] << ' ' << p.y[i] << ' ' << p.z[i] << ' ' << p.vx[i] << ' ' << p.vy[i] << ' '
      << p.vz[i] << ' ' << p.radius[i] << ' ' << p.fx[i] << ' ' << p.fy[i] << ' ' << p.fz[i]
      << '\n';
  const Mat3 sc = measure(s).stress.contact;
  f << "contact_stress";
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) f << ' ' << sc(a, b);
  f << '\n';
}

Reference read() {
  std::ifstream f(kPath);
  if (!f) throw std::runtime_error(std::string("cannot open ") + kPath);
  std::string line, key;
  std::getline(f, line);  // comment
  Reference ref;
  int clip = 0;
  std::size_t n = 0;
  f >> key >> ref.material.density >> ref.material.stiffness >> ref.material.damping >>
      ref.material.background_damping >> clip;
  ref.material.clip_attraction = clip != 0;
  f >> key >> ref.lengths.x() >> ref.lengths.y() >> ref.lengths.z();
  f >> key >> ref.rates.x() >> ref.rates.y() >> ref.rates.z();
  f >> key >> n;
  for (std::size_t i = 0; i < n; ++i) {
    double x, y, z, vx, vy, vz, r, fx, fy, fz;
    f >> x >> y >> z >> vx >> vy >> vz >> r >> fx >> fy >> fz;
    ref.particles.add(x, y, z, r, ref.material.density);
    ref.particles.vx.back() = vx;
    ref.particles.vy.back() = vy;
    ref.particles.vz.back() = vz;
    ref.particles.fx.back() = fx;
    ref.particles.fy.back() = fy;
    ref.particles.fz.back() = fz;
  }
  f >> key;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) f >> ref.contact_stress(a, b);
  if (!f || key != "contact_stress") throw std::runtime_error("malformed reference file");
  return ref;
}

// Independent all-pairs evaluation of f = k delta + gamma d(delta)/dt - gamma_b v.
void naive_forces(const Reference& ref, std::vector<Vec3>& force, Mat3& stress) {
  const Particles& p = ref.particles;
  const Material& m = ref.material;
  force.assign(p.size(), Vec3::Zero());
  stress.setZero();
  for (std::size_t i = 0; i < p.size(); ++i)
    force[i] = -m.background_damping * Vec3(p.vx[i], p.vy[i], p.vz[i]);
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      Vec3 d(p.x[i] - p.x[j], p.y[i] - p.y[j], p.z[i] - p.z[j]);
      for (int k = 0; k < 3; ++k) d[k] -= ref.lengths[k] * std::round(d[k] / ref.lengths[k]);
      const double dist = d.norm();
      const double delta = p.radius[i] + p.radius[j] - dist;
      if (delta <= 0) continue;
      const Vec3 n = d / dist;
      const Vec3 vrel =
          Vec3(p.vx[i] - p.vx[j], p.vy[i] - p.vy[j], p.vz[i] - p.vz[j]) + ref.rates.cwiseProduct(d);
      const double f = m.stiffness * delta + m.damping * (-n.dot(vrel));
      force[i] += f * n;
      force[j] -= f * n;
      stress += f * dist * n * n.transpose();
    }
  stress /= ref.lengths.prod();
}

TEST(Reference, ForcesAndStressMatchStoredFile) {
  if (std::getenv("DEMCAL_REGENERATE_REFERENCE")) {
    const Reference in = make_inputs();
    write(in, engine(in));
    GTEST_SKIP() << "regenerated " << kPath;
  }
  const Reference ref = read();
  ASSERT_EQ(ref.particles.size(), 60u);
  const System s = engine(ref);
  double fscale = 0.0;
  for (std::size_t i = 0; i < ref.particles.size(); ++i)
    fscale = std::max(fscale, std::abs(ref.particles.fx[i]));
  ASSERT_GT(fscale, 0.0);
  std::vector<Vec3> naive;
  Mat3 naive_stress;
  naive_forces(ref, naive, naive_stress);
  const double tol = 1e-12 * fscale;
  for (std::size_t i = 0; i < ref.particles.size(); ++i) {
    const Vec3 stored(ref.particles.fx[i], ref.particles.fy[i], ref.particles.fz[i]);
    const Vec3 now(s.particles().fx[i], s.particles().fy[i], s.particles().fz[i]);
    EXPECT_LT((now - stored).norm(), tol) << "particle " << i;
    EXPECT_LT((naive[i] - stored).norm(), tol) << "particle " << i << " (naive)";
  }
  const Mat3 stress = measure(s).stress.contact;
  EXPECT_LT((stress - ref.contact_stress).norm(), 1e-12 * ref.contact_stress.norm());
  EXPECT_LT((naive_stress - ref.contact_stress).norm(), 1e-12 * ref.contact_stress.norm());
}

}  // namespace
}  // namespace demcal::dem
