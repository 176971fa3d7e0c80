#include "kernels.hpp"

#include "demcal/dem/cell.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <limits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

// The SIMD pragmas below are requests: clang warns when it cannot honour one (for example under
// the sanitizers of the fuzz build), which is a missed optimisation, not an error.
#if defined(__clang__)
#pragma clang diagnostic ignored "-Wpass-failed"
#endif

namespace demcal::dem::detail {

namespace {

// Wraps a coordinate that has moved by less than one box length since it was in [0, l).
inline double wrap_near(double x, double l) {
  x = x < 0.0 ? x + l : x;
  return x >= l ? x - l : x;
}

// x if keep, else +0.0, without a branch: x with its bits masked by all ones or all zeros, so
// the kept value is x exactly (sign, NaN and all) and the other an exact +0.0. The mask is hidden
// from the optimiser, which otherwise turns the select back into a branch, mispredicted at each
// change of the force kernel's first particle.
[[gnu::always_inline]] inline double kept_or_zero(double x, bool keep) {
  std::uint64_t mask = 0 - static_cast<std::uint64_t>(keep);
#if defined(__SSE2__)
  // In the vector registers, where x is: a round trip through the integer ones would lengthen
  // the running sums' dependency chain.
  __m128i m = _mm_cvtsi64_si128(static_cast<long long>(mask));
  __asm__("" : "+x"(m));  // emits nothing
  return _mm_cvtsd_f64(_mm_and_pd(_mm_set_sd(x), _mm_castsi128_pd(m)));
#else
#if defined(__GNUC__)
  __asm__("" : "+r"(mask));  // emits nothing
#endif
  return std::bit_cast<double>(std::bit_cast<std::uint64_t>(x) & mask);
#endif
}

}  // namespace

// GCC builds each kernel for AVX-512, AVX2 and baseline x86-64 and picks one at load time. Off for
// other compilers and under the address sanitizer, which does not follow the resolver.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && \
    !defined(__SANITIZE_ADDRESS__)
#define DEMCAL_KERNEL_CLONES \
  __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define DEMCAL_KERNEL_CLONES
#endif

namespace {

// The body of add_contact_forces(), inlined into each instruction-set version; Halo = false
// leaves the partner test out of the serial pass 2, Masked picks its form (see there). The law
// gives the normal force of each pair from its overlap and overlap rate, in the vector loop.
template <CentralContactLaw Law, bool Halo, bool Masked>
[[gnu::always_inline]] inline void contact_forces(const ForceKernelInput& in, const Law& law_in,
                                                  std::uint32_t i_begin, std::uint32_t i_end,
                                                  const ForceTargets& out) {
  const Law law = law_in;  // a local copy: its fields stay in registers through the loops
  double* const fx = out.fx;
  double* const fy = out.fy;
  double* const fz = out.fz;
  const std::uint32_t split = out.split;
  const double* __restrict x = in.x;
  const double* __restrict y = in.y;
  const double* __restrict z = in.z;
  const double* __restrict vx = in.vx;
  const double* __restrict vy = in.vy;
  const double* __restrict vz = in.vz;
  const std::uint32_t* __restrict first = in.firsts;
  const std::uint32_t* __restrict second = in.neighbors;
  const double lx = in.lx, ly = in.ly, lz = in.lz;
  const double hx = 0.5 * lx, hy = 0.5 * ly, hz = 0.5 * lz;
  const double ex = in.ex, ey = in.ey, ez = in.ez;
  // Pass 1 (vector) writes the force of each pair of a chunk to a; pass 2 (scalar) adds them up.
  constexpr std::uint32_t kChunk = 256;
  alignas(64) double ax[kChunk], ay[kChunk], az[kChunk];

  const std::uint32_t* __restrict offsets = in.offsets;
  // Masked: the next particle whose total is to be added; else the first particle of the sum.
  std::uint32_t i = i_begin;
  std::uint32_t previous = std::numeric_limits<std::uint32_t>::max();  // a of the last pair
  double gx = 0.0, gy = 0.0, gz = 0.0;  // force on the first particle, summed over its pairs
  const std::uint32_t q_end = offsets[i_end];
  for (std::uint32_t q0 = offsets[i_begin]; q0 < q_end; q0 += kChunk) {
    const std::uint32_t m = std::min(kChunk, q_end - q0);
    const std::uint32_t* __restrict is = first + q0;
    const std::uint32_t* __restrict js = second + q0;
    const double* __restrict rs = in.rsum + q0;
#pragma omp simd
    for (std::uint32_t t = 0; t < m; ++t) {
      const std::uint32_t a = is[t], b = js[t];
      const double dx = minimum_image_1d(x[a] - x[b], lx, hx);
      const double dy = minimum_image_1d(y[a] - y[b], ly, hy);
      const double dz = minimum_image_1d(z[a] - z[b], lz, hz);
      const double d2 = dx * dx + dy * dy + dz * dz;
      const double rsum = rs[t];
      const bool touching = d2 < rsum * rsum;
      // Out of contact the distance is at least rsum > 0, so the division is finite there.
      const double dist = std::sqrt(d2);
      const double inv = 1.0 / dist;
      const double nx = dx * inv, ny = dy * inv, nz = dz * inv;
      // d(delta)/dt = -n . (v_a - v_b + rate (*) d)
      const double rvx = vx[a] - vx[b] + ex * dx;
      const double rvy = vy[a] - vy[b] + ey * dy;
      const double rvz = vz[a] - vz[b] + ez * dz;
      const double overlap_rate = -(rvx * nx + rvy * ny + rvz * nz);
      double f = law.normal_force(rsum - dist, overlap_rate);
      f = touching ? f : 0.0;
      ax[t] = f * nx;
      ay[t] = f * ny;
      az[t] = f * nz;
    }
    // Pass 2, in list order, one pair after the other, so that the sums do not depend on the
    // chunking. A pair out of contact adds an exact zero: the result does not depend on which
    // non-touching pairs the list happens to hold either, which keeps resumed runs bitwise
    // identical. The reaction -f goes onto the partner b at once; the force on the first
    // particle a is summed over its pairs in order and added once. Two forms, with bitwise the
    // same forces (docs/benchmarks.md, "Branch-free first-particle sums"):
    //  - Masked: the running sum restarts at a's first pair through a bit mask and replaces the
    //    pair's force in the chunk buffer; the sum at a's last pair is a's total, which the loop
    //    after this one adds to f[a]. f[a] is complete by then: its other terms are reactions
    //    from pairs (j, a) with j < a, all listed before a's own pairs, so the order of its
    //    additions is as if the total were added at the last pair. No branch per pair.
    //  - otherwise a branch adds the sum to f[a] when a changes. The change comes every five
    //    pairs or so, irregularly: the branch is mispredicted on a long list, but on a short one
    //    the predictor learns the pattern, which repeats every step between rebuilds, and this
    //    form does less work.
    for (std::uint32_t t = 0; t < m; ++t) {
      const std::uint32_t a = is[t], b = js[t];
      const double rx = ax[t], ry = ay[t], rz = az[t];
      if constexpr (Masked) {
        const bool same = a == previous;  // false at a's first pair: the sum restarts
        previous = a;
        gx = kept_or_zero(gx, same) + rx;
        gy = kept_or_zero(gy, same) + ry;
        gz = kept_or_zero(gz, same) + rz;
        ax[t] = gx;
        ay[t] = gy;
        az[t] = gz;
      } else {
        if (a != i) {
          fx[i] += gx;
          fy[i] += gy;
          fz[i] += gz;
          gx = gy = gz = 0.0;
          i = a;
        }
        gx += rx;
        gy += ry;
        gz += rz;
      }
      const bool halo = Halo && b >= split;  // a partner owned by a later thread: into the halo
      double* const tx = halo ? out.hx : fx;
      double* const ty = halo ? out.hy : fy;
      double* const tz = halo ? out.hz : fz;
      tx[b] -= rx;
      ty[b] -= ry;
      tz[b] -= rz;
    }
    if constexpr (Masked) {
      // The particles whose last pair is in this chunk get their totals; one whose pairs go on
      // into the next chunk carries its running sum over (gx, gy, gz).
      const std::uint32_t q_next = q0 + m;
      for (; i < i_end && offsets[i + 1] <= q_next; ++i) {
        const std::uint32_t e = offsets[i + 1];
        if (e == offsets[i]) {
          continue;  // no pairs
        }
        fx[i] += ax[e - 1 - q0];
        fy[i] += ay[e - 1 - q0];
        fz[i] += az[e - 1 - q0];
      }
    }
  }
  if (!Masked && i < i_end) {
    fx[i] += gx;
    fy[i] += gy;
    fz[i] += gz;
  }
}

// The kernel's four forms for one law, chosen per call; each overload of add_contact_forces() is
// this for its law, built for each instruction set.
template <CentralContactLaw Law>
[[gnu::always_inline]] inline void dispatch_contact_forces(const ForceKernelInput& in,
                                                           const Law& law, std::uint32_t i_begin,
                                                           std::uint32_t i_end,
                                                           const ForceTargets& out) {
  const bool masked = in.offsets[i_end] - in.offsets[i_begin] >= in.masked_from_pairs;
  if (out.hx != nullptr) {
    if (masked) {
      contact_forces<Law, true, true>(in, law, i_begin, i_end, out);
    } else {
      contact_forces<Law, true, false>(in, law, i_begin, i_end, out);
    }
  } else {
    if (masked) {
      contact_forces<Law, false, true>(in, law, i_begin, i_end, out);
    } else {
      contact_forces<Law, false, false>(in, law, i_begin, i_end, out);
    }
  }
}

}  // namespace

DEMCAL_KERNEL_CLONES
void add_contact_forces(const ForceKernelInput& in, const LinearSpringDashpot& law,
                        std::uint32_t i_begin, std::uint32_t i_end, const ForceTargets& out) {
  dispatch_contact_forces(in, law, i_begin, i_end, out);
}

namespace {

// The half kick v += (dt/2) f/m and, with Drift, the drift, wrap, displacement and damping force
// of kick_drift(); with Finish, the previous step's second half kick first, as a separate addition
// of the same term (bitwise the result of kick() and then kick_drift(), in one pass). Inlined into
// each instruction-set version of its callers. Returns the largest excess of the displacements
// over their allowances (-infinity without Drift), or +infinity when some particle ended outside
// the box.
template <bool Drift, bool Finish>
[[gnu::always_inline]] inline double advance(const MotionArrays& a, std::size_t i_begin,
                                             std::size_t i_end, double dt, const double* stretch,
                                             const double* lengths, const BuildFractions* s0,
                                             double allowance, double damping) {
  double* __restrict x = a.x;
  double* __restrict y = a.y;
  double* __restrict z = a.z;
  double* __restrict vx = a.vx;
  double* __restrict vy = a.vy;
  double* __restrict vz = a.vz;
  double* __restrict fx = a.fx;
  double* __restrict fy = a.fy;
  double* __restrict fz = a.fz;
  const double* __restrict im = a.inv_mass;
  const double h = 0.5 * dt;
  const double sx = Drift ? stretch[0] : 1.0, sy = Drift ? stretch[1] : 1.0;
  const double sz = Drift ? stretch[2] : 1.0;
  const double lx = Drift ? lengths[0] : 1.0, ly = Drift ? lengths[1] : 1.0;
  const double lz = Drift ? lengths[2] : 1.0;
  const double ilx = 1.0 / lx, ily = 1.0 / ly, ilz = 1.0 / lz;
  const double* __restrict sx0 = Drift ? s0->sx : nullptr;
  const double* __restrict sy0 = Drift ? s0->sy : nullptr;
  const double* __restrict sz0 = Drift ? s0->sz : nullptr;
  const float* __restrict extra = Drift ? s0->extra : nullptr;
  int outside = 0;
  double worst = -std::numeric_limits<double>::infinity();
#pragma omp simd reduction(| : outside) reduction(max : worst)
  for (std::size_t i = i_begin; i < i_end; ++i) {
    const double c = h * im[i];
    double wx = vx[i], wy = vy[i], wz = vz[i];
    if constexpr (Finish) {
      wx = wx + c * fx[i];
      wy = wy + c * fy[i];
      wz = wz + c * fz[i];
    }
    const double ux = wx + c * fx[i], uy = wy + c * fy[i], uz = wz + c * fz[i];
    vx[i] = ux;
    vy[i] = uy;
    vz[i] = uz;
    if constexpr (Drift) {
      const double px = wrap_near((x[i] + ux * dt) * sx, lx);
      const double py = wrap_near((y[i] + uy * dt) * sy, ly);
      const double pz = wrap_near((z[i] + uz * dt) * sz, lz);
      x[i] = px;
      y[i] = py;
      z[i] = pz;
      const bool in = (px >= 0.0) & (px < lx) & (py >= 0.0) & (py < ly) & (pz >= 0.0) & (pz < lz);
      outside |= in ? 0 : 1;
      const double u2 =
          displacement2(px, py, pz, sx0[i], sy0[i], sz0[i], ilx, ily, ilz, lx, ly, lz);
      const double excess = displacement_excess2(u2, allowance, extra[i]);
      worst = worst > excess ? worst : excess;
      fx[i] = -damping * ux;
      fy[i] = -damping * uy;
      fz[i] = -damping * uz;
    }
  }
  return outside == 0 ? worst : std::numeric_limits<double>::infinity();
}

}  // namespace

DEMCAL_KERNEL_CLONES
double kick_drift(const MotionArrays& a, std::size_t i_begin, std::size_t i_end, double dt,
                  const double stretch[3], const double lengths[3], const BuildFractions& s0,
                  double allowance, double damping, bool finish_kick) {
  if (finish_kick) {
    return advance<true, true>(a, i_begin, i_end, dt, stretch, lengths, &s0, allowance, damping);
  }
  return advance<true, false>(a, i_begin, i_end, dt, stretch, lengths, &s0, allowance, damping);
}

DEMCAL_KERNEL_CLONES
void kick(const MotionArrays& a, std::size_t i_begin, std::size_t i_end, double dt) {
  advance<false, false>(a, i_begin, i_end, dt, nullptr, nullptr, nullptr, 0.0, 0.0);
}

namespace {

// Bit t set where flag t of the group of kSearchGroup = 8 has its sign bit set: with SSE2 by
// movemask, two flags at a time, instead of a compare and a set per flag.
[[gnu::always_inline]] inline unsigned group_mask(const double* flags) {
  static_assert(kSearchGroup == 8);
#if defined(__SSE2__)
  unsigned mask = 0;
  for (unsigned t = 0; t < kSearchGroup; t += 2) {
    mask |= static_cast<unsigned>(_mm_movemask_pd(_mm_load_pd(flags + t))) << t;
  }
  return mask;
#else
  unsigned mask = 0;
  for (unsigned t = 0; t < kSearchGroup; ++t) mask |= (std::signbit(flags[t]) ? 1u : 0u) << t;
  return mask;
#endif
}

}  // namespace

DEMCAL_KERNEL_CLONES
void find_partners(const PartnerSearch& s, std::size_t i_begin, std::size_t i_end,
                   std::vector<std::uint32_t>& out, std::uint32_t* counts) {
  const double lx = s.lx, ly = s.ly, lz = s.lz;
  const auto nx = static_cast<std::uint32_t>(s.nc[0]), ny = static_cast<std::uint32_t>(s.nc[1]);
  const std::uint32_t* __restrict bindex = s.bindex;
  const std::uint32_t* __restrict start = s.cell_start;
  constexpr std::uint32_t kBlock = 64;   // candidates per pass of the distance test
  alignas(64) double take[kBlock];       // -1 (sign bit set): the candidate is a partner, else 0
  std::array<std::uint32_t, 256> found;  // partners taken, not yet appended to out
  // The candidate runs [q, q_end) of the binned order for the particles of one cell: its stencil
  // rows, each one run unless it wraps around, without the leading cells that hold no particle
  // beyond the first particle the runs were made for. A later particle of the same cell (higher
  // index) reuses them: the cells it could drop are a superset, and the few candidates j < i
  // left in are rejected by the index test, so the partners found are the same.
  // (q, q_end) of at most two runs (a row wraps around at most once) in each of the 3 x 3 rows.
  std::array<std::uint32_t, std::size_t{36}> runs;  // 2 runs x (q, q_end) x 9 rows
  std::size_t n_runs = 0;
  std::uint32_t runs_cell = std::numeric_limits<std::uint32_t>::max();
  for (std::size_t i = i_begin; i < i_end; ++i) {
    const std::size_t first = out.size();
    std::size_t count = 0;
    const std::uint32_t c = s.particle_cell[i];
    const double xi = s.x[i], yi = s.y[i], zi = s.z[i], skin = s.skin;
    const double ri = s.r[i] + static_cast<double>(s.extra[i]);
    const double di = static_cast<double>(i);
    if (c != runs_cell) {
      runs_cell = c;
      n_runs = 0;
      const int* wx = s.wrapped[0] + std::size_t{3} * (c % nx);
      const int* wy = s.wrapped[1] + std::size_t{3} * (c / nx % ny);
      const int* wz = s.wrapped[2] + std::size_t{3} * (c / nx / ny);
      for (int a = 0; a < s.noff[2]; ++a) {
        for (int b = 0; b < s.noff[1]; ++b) {
          const std::uint32_t row =
              (static_cast<std::uint32_t>(wz[a]) * ny + static_cast<std::uint32_t>(wy[b])) * nx;
          for (int k = 0; k < s.noff[0];) {
            int e = k + 1;
            while (e < s.noff[0] && wx[e] == wx[e - 1] + 1) {
              ++e;
            }
            // A cell holds its particles in increasing index order: the run's leading cells with
            // no particle beyond i are dropped at once (whole rows, in about half the stencil,
            // once the particles are sorted).
            while (k < e) {
              const std::uint32_t cell = row + static_cast<std::uint32_t>(wx[k]);
              if (start[cell + 1] > start[cell] && bindex[start[cell + 1] - 1] > i) {
                break;
              }
              ++k;
            }
            const std::uint32_t q_end = start[row + static_cast<std::uint32_t>(wx[e - 1]) + 1];
            const std::uint32_t q = k < e ? start[row + static_cast<std::uint32_t>(wx[k])] : q_end;
            k = e;
            if (q < q_end) {
              runs[n_runs++] = q;
              runs[n_runs++] = q_end;
            }
          }
        }
      }
    }
    for (std::size_t r = 0; r < n_runs; r += 2) {
      const std::uint32_t q_end = runs[r + 1];
      for (std::uint32_t q = runs[r]; q < q_end; q += kBlock) {
        const std::uint32_t m = std::min(kBlock, q_end - q);
        // Whole groups, so that no scalar remainder loop branches on every minimum image;
        // the flags past m are read from the padding or the next cells and not used.
        const std::uint32_t padded = (m + kSearchGroup - 1) / kSearchGroup * kSearchGroup;
        // Offset pointers: indexed by q + t (unsigned, may wrap) the loads are not seen to
        // be contiguous and become gathers.
        const double* __restrict cx = s.bx + q;
        const double* __restrict cy = s.by + q;
        const double* __restrict cz = s.bz + q;
        const double* __restrict cr = s.br + q;
        const std::uint32_t* __restrict ci = bindex + q;
#pragma omp simd
        for (std::uint32_t t = 0; t < padded; ++t) {
          const double dx = minimum_image_1d(xi - cx[t], lx, 0.5 * lx);
          const double dy = minimum_image_1d(yi - cy[t], ly, 0.5 * ly);
          const double dz = minimum_image_1d(zi - cz[t], lz, 0.5 * lz);
          const double reach = ri + cr[t] + skin;  // summed as the list's definition reads
          const double beyond = static_cast<double>(ci[t]) - di;
          const bool within = dx * dx + dy * dy + dz * dz < reach * reach;
          take[t] = (within & (beyond > 0.0)) ? -1.0 : 0.0;
        }
        // About one candidate in twenty is taken: visit the set bits of each group's mask.
        for (std::uint32_t g = 0; g < m; g += kSearchGroup) {
          unsigned mask = group_mask(take + g);
          if (m - g < kSearchGroup) {
            mask &= (1u << (m - g)) - 1u;
          }
          while (mask != 0) {
            found[count++] = bindex[q + g + static_cast<unsigned>(std::countr_zero(mask))];
            mask &= mask - 1;
            if (count == found.size()) {
              out.insert(out.end(), found.begin(), found.end());
              count = 0;
            }
          }
        }
      }
    }
    out.insert(out.end(), found.begin(), found.begin() + static_cast<std::ptrdiff_t>(count));
    // Runs are visited in stencil order; sort so the list order depends only on the state
    // (insertion sort: a few partners each).
    for (std::size_t a = first + 1; a < out.size(); ++a) {
      const std::uint32_t v = out[a];
      std::size_t b = a;
      for (; b > first && out[b - 1] > v; --b) {
        out[b] = out[b - 1];
      }
      out[b] = v;
    }
    counts[i] = static_cast<std::uint32_t>(out.size() - first);
  }
}

DEMCAL_KERNEL_CLONES
double max_excess2(const double* x, const double* y, const double* z, const BuildFractions& s0,
                   std::size_t i_begin, std::size_t i_end, const double lengths[3],
                   double allowance) {
  const double lx = lengths[0], ly = lengths[1], lz = lengths[2];
  const double ilx = 1.0 / lx, ily = 1.0 / ly, ilz = 1.0 / lz;
  const double* __restrict sx0 = s0.sx;
  const double* __restrict sy0 = s0.sy;
  const double* __restrict sz0 = s0.sz;
  const float* __restrict extra = s0.extra;
  double worst = -std::numeric_limits<double>::infinity();
#pragma omp simd reduction(max : worst)
  for (std::size_t i = i_begin; i < i_end; ++i) {
    const double u2 =
        displacement2(x[i], y[i], z[i], sx0[i], sy0[i], sz0[i], ilx, ily, ilz, lx, ly, lz);
    const double excess = displacement_excess2(u2, allowance, extra[i]);
    worst = worst > excess ? worst : excess;
  }
  return worst;
}

}  // namespace demcal::dem::detail
