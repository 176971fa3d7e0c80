#pragma once
// The loops of the time step, written for speed: the contact forces (the hot loop of the engine),
// the two half kicks and drift of velocity Verlet, the displacements against their allowances for
// the neighbour list's rebuild test and the neighbour list's partner search. Each works on an index
// range, so that System and NeighborList can split it over threads.
//
// All are compiled for several instruction sets (AVX-512, AVX2, baseline x86-64) and dispatched at
// run time, so one binary uses the vector instructions of the machine it runs on. The file is
// compiled with -fno-trapping-math, without which GCC leaves the loops with minimum images
// scalar on AVX2 and SSE2, and with -mprefer-vector-width=256, so that the AVX-512 version uses
// 256-bit vectors (the reason is in dem/CMakeLists.txt).
//
// The force kernel visits the same pairs as for_each_contact() and uses the same contact definition
// (a listed pair with minimum-image distance below r_i + r_j); it is a template over the contact
// law (contact_law.hpp), which it calls for every listed pair, and written for speed rather than
// generality:
//   - branch-free: every listed pair is evaluated and a pair out of contact contributes a force of
//     exactly zero, so the roughly one-in-three non-contacts cost no branch mispredictions;
//   - the pair forces are computed in one flat OpenMP SIMD loop over all listed pairs (chunk by
//     chunk, with gathers; the contact distances r_i + r_j come with the list), then summed onto
//     the particles by a scalar pass in list order, for long lists without a branch per pair.
// The force on i is summed over its list and added once. For a given machine and thread count the
// result is deterministic; across instruction sets it differs only by round-off (the order of the
// vector reduction and fused multiply-adds differ).
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "demcal/dem/cell.hpp"
#include "demcal/dem/contact_law.hpp"

namespace demcal::dem::detail {

// |(s - s0) L|^2 for the position (x, y, z) in the box of lengths l (inverses il), s = x / L and
// the build fractions s0 in [0, 1): the minimum image in fractional space.
[[gnu::always_inline]] inline double displacement2(double x, double y, double z, double sx0,
                                                   double sy0, double sz0, double ilx, double ily,
                                                   double ilz, double lx, double ly, double lz) {
  const double dx = minimum_image_1d(x * ilx - sx0, 1.0, 0.5) * lx;
  const double dy = minimum_image_1d(y * ily - sy0, 1.0, 0.5) * ly;
  const double dz = minimum_image_1d(z * ilz - sz0, 1.0, 0.5) * lz;
  return dx * dx + dy * dy + dz * dz;
}

// The excess u2 - (allowance + e)^2 of a squared displacement u2 over the allowance of a particle
// with extra skin e (NeighborList::max_excess2()): negative while the particle keeps the list
// valid.
[[gnu::always_inline]] inline double displacement_excess2(double u2, double allowance, float e) {
  const double room = allowance + static_cast<double>(e);
  return u2 - room * room;
}

// Asks for the cache line of p in the exclusive state, ahead of a store to it. For lines another
// core has read: the store would otherwise wait for the ownership request when it drains from the
// store buffer, one line after another; prefetched, the requests overlap. PREFETCHW on x86-64
// (a no-op on processors without it), a store prefetch elsewhere.
inline void prefetch_for_write(const double* p) {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  asm volatile("prefetchw %0" : : "m"(*p));
#else
  __builtin_prefetch(p, 1, 3);
#endif
}

struct ForceKernelInput {
  const double* x;
  const double* y;
  const double* z;
  const double* vx;
  const double* vy;
  const double* vz;
  const std::uint32_t* offsets;
  const std::uint32_t* neighbors;  // second particle j of each listed pair
  const std::uint32_t* firsts;     // first particle i of each listed pair
  const double* rsum;              // contact distance r_i + r_j of each listed pair
  double lx, ly, lz;               // box lengths
  double ex, ey, ez;               // strain rates d(ln L)/dt of the cell (affine relative velocity)
  // Calls with at least this many pairs sum the forces on the first particles without a branch
  // (SystemOptions::masked_sums_from_pairs).
  std::uint32_t masked_from_pairs;
};

// Where add_contact_forces() puts the forces: those on particles below `split` go to f, those on
// partners j >= split to h (a thread's halo buffer, indexed like the particles). h = nullptr
// (a serial call) puts every force into f.
struct ForceTargets {
  double* fx;
  double* fy;
  double* fz;
  double* hx;
  double* hy;
  double* hz;
  std::uint32_t split;
};

// Adds the contact forces of law `law` of particles i in [i_begin, i_end) and of their listed
// partners j to the targets. With split >= i_end every force on an i lands in f. One overload per
// law, each an instance of the one kernel template in kernels.cpp.
void add_contact_forces(const ForceKernelInput& in, const LinearSpringDashpot& law,
                        std::uint32_t i_begin, std::uint32_t i_end, const ForceTargets& out);

// What add_frictional_forces() reads besides the pairs: the angular velocities (nullptr when
// the particles do not rotate), the radii, the contact history (ContactHistory::values(), the
// law's kHistory doubles per listed pair, advanced in place) and the step.
struct FrictionalKernelInput {
  ForceKernelInput pairs;
  const double* wx;
  const double* wy;
  const double* wz;
  const double* radius;
  double* history;
  double dt;
};

// Where add_frictional_forces() adds the forces and torques (every one in place).
struct FrictionalTargets {
  double* fx;
  double* fy;
  double* fz;
  double* tx;  // nullptr for a law without torques
  double* ty;
  double* tz;
};

// One step of the frictional contact law `law` (a FrictionalContactLaw of contact_laws.hpp; one
// instance per law, each built for each instruction set) for the listed pairs of particles i in
// [i_begin, i_end): advances the history of each touching pair, zeroes that of
// each listed pair out of contact and adds the forces and torques to the targets. Bitwise what
// add_frictional_contacts() (contact_loop.hpp) gives with the same mutable history: the law is
// evaluated in a vector loop over the pairs and the results added in list order, each touching
// pair's force to i and its opposite to j, then its torques, in the order of that loop. Returns
// the number of contacts at their Coulomb limit (ContactOutput::sliding).
template <class Law>
std::size_t add_frictional_forces(const FrictionalKernelInput& in, const Law& law,
                                  std::uint32_t i_begin, std::uint32_t i_end,
                                  const FrictionalTargets& out);

// The arrays of the particles that the integrator updates.
struct MotionArrays {
  double* x;
  double* y;
  double* z;
  double* vx;
  double* vy;
  double* vz;
  double* fx;  // read by the kicks, set to the damping force by kick_drift()
  double* fy;
  double* fz;
  const double* inv_mass;
};

// The fractional positions s0 = x / L of the particles at the last neighbour-list build, and their
// extra skins e (NeighborList::extra_skins()).
struct BuildFractions {
  const double* sx;
  const double* sy;
  const double* sz;
  const float* extra;
};

// Velocity Verlet's first half: v += (dt/2) f/m, then x = (x + v dt) * stretch, wrapped into
// [0, L) for particles that moved by less than one box length; then f = -damping v, the background
// damping force of the new (half-step) velocity, with which the step's force sum begins (one pass
// over v and f fewer than a separate loop). Returns the largest excess |u|^2 - (allowance + e)^2
// of the displacements since the build over their allowances, as max_excess2() computes it from
// the new positions (one pass instead of two; -infinity for an empty range), or +infinity when
// some particle ended outside [0, L) (moved further, or not finite): the caller then wraps those
// exactly and measures afresh. allowance: NeighborList::displacement_allowance() of the new box.
// finish_kick: first give the previous step's second half kick, which System::run() defers to this
// pass (bitwise the same as kick() and then kick_drift(), one pass over the particles fewer).
double kick_drift(const MotionArrays& a, std::size_t i_begin, std::size_t i_end, double dt,
                  const double stretch[3], const double lengths[3], const BuildFractions& s0,
                  double allowance, double damping, bool finish_kick);

// Velocity Verlet's second half: v += (dt/2) f/m.
void kick(const MotionArrays& a, std::size_t i_begin, std::size_t i_end, double dt);

// The largest excess |u|^2 - (allowance + e)^2 over [i_begin, i_end), u = (s - s0) L the
// displacement since the build, s = x / L the fractional coordinates (minimum image in fractional
// space, s and s0 in [0, 1)), e the extra skins; -infinity for an empty range.
double max_excess2(const double* x, const double* y, const double* z, const BuildFractions& s0,
                   std::size_t i_begin, std::size_t i_end, const double lengths[3],
                   double allowance);

// What the neighbour-list search reads: the particles binned into cells (positions, radii and
// indices in cell order, padded with kSearchGroup - 1 particles out of everybody's reach), the
// cells (start of each in the binned order; cell (cx, cy, cz) is (cz ny + cy) nx + cx) with
// their periodic stencil per axis, the particles' own positions and cells, and the box.
struct PartnerSearch {
  const double* bx;
  const double* by;
  const double* bz;
  const double* br;
  const std::uint32_t* bindex;
  const std::uint32_t* cell_start;
  const std::uint32_t* particle_cell;
  const double* x;
  const double* y;
  const double* z;
  const double* r;
  const float* extra;  // extra skins: a particle reaches as far as r + e + skin/2
  // wrapped[k][3 c + a]: the a-th of noff[k] stencil neighbours of cell coordinate c on axis k.
  const int* wrapped[3];
  int nc[3];
  int noff[3];
  double lx, ly, lz;
  double skin;
};

// Candidates tested together by find_partners() (one vector operation each).
inline constexpr std::uint32_t kSearchGroup = 8;

// Appends the partners j > i of each particle i in [i_begin, i_end) to out (minimum-image
// distance below (r_i + e_i) + (r_j + e_j) + skin), each particle's in increasing order, and sets
// counts[i] to their number.
void find_partners(const PartnerSearch& s, std::size_t i_begin, std::size_t i_end,
                   std::vector<std::uint32_t>& out, std::uint32_t* counts);

// Calls f(bounds[t], bounds[t + 1]) for each of the bounds.size() - 1 contiguous index ranges,
// in parallel (one range per thread) when there are several. Returns the largest value f
// returned (f returns double).
template <class F>
double max_over_ranges(std::span<const std::size_t> bounds, F&& f) {
  const std::size_t nt = bounds.size() - 1;
  if (nt <= 1) {
    return f(bounds.front(), bounds.back());
  }
  double worst = -std::numeric_limits<double>::infinity();
  const int threads = static_cast<int>(nt);
#pragma omp parallel for schedule(static) num_threads(threads) reduction(max : worst)
  for (std::size_t t = 0; t < nt; ++t) {
    const double v = f(bounds[t], bounds[t + 1]);
    worst = v > worst ? v : worst;
  }
  return worst;
}

}  // namespace demcal::dem::detail
