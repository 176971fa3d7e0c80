// The frictional contact loop (add_frictional_forces(), kernels.hpp), compiled apart from the
// frictionless kernels with -ffp-contract=off (dem/CMakeLists.txt): its vector versions must give
// bitwise the results of the scalar law that the rest of the engine evaluates (contact_loop.hpp),
// so no multiply-add may be fused.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "demcal/dem/cell.hpp"
#include "demcal/dem/contact_laws.hpp"
#include "kernels.hpp"

namespace demcal::dem::detail {

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && \
    !defined(__SANITIZE_ADDRESS__)
#define DEMCAL_FRICTION_CLONES \
  __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define DEMCAL_FRICTION_CLONES
#endif

namespace {

// Eight contacts side by side (GCC's vector extensions): two independent 4-wide halves on AVX2
// and AVX-512 at 256 bits, whose long chains of divisions and square roots overlap; four on
// baseline x86-64.
constexpr std::uint32_t kLanes = 8;
using Lanes = double __attribute__((vector_size(kLanes * sizeof(double))));

[[gnu::always_inline]] inline Lanes minimum_image(Lanes d, double l, double half) {
  d = d > half ? d - l : d;
  return d < -half ? d + l : d;
}

// The values of p at the kLanes indices i.
[[gnu::always_inline]] inline Lanes gather(const double* p, const std::uint32_t* i) {
  static_assert(kLanes == 8);
  return Lanes{p[i[0]], p[i[1]], p[i[2]], p[i[3]], p[i[4]], p[i[5]], p[i[6]], p[i[7]]};
}

// Stores the kLanes values of v at p.
[[gnu::always_inline]] inline void put(double* p, Lanes v) {
  std::memcpy(p, &v, sizeof v);
}

// The body of add_frictional_forces() for one law, inlined into each instruction-set version.
// Pass 1 evaluates the law for the listed pairs of a chunk, kLanes at a time (law.evaluate() on
// vectors), with the geometry of for_each_contact() and contact_geometry() operation by
// operation, and writes each pair's force and torques (-0.0 out of contact) to the chunk buffers
// and its history back (zero out of contact); pass 2 (scalar) adds them in list order.
template <class Law>
[[gnu::always_inline]] inline std::size_t frictional_forces(const FrictionalKernelInput& fin,
                                                            const Law& law_in,
                                                            std::uint32_t i_begin,
                                                            std::uint32_t i_end,
                                                            const FrictionalTargets& out) {
  constexpr int kW = Law::kHistory;
  const Law law = law_in;
  const ForceKernelInput& in = fin.pairs;
  const double* __restrict x = in.x;
  const double* __restrict y = in.y;
  const double* __restrict z = in.z;
  const double* __restrict vx = in.vx;
  const double* __restrict vy = in.vy;
  const double* __restrict vz = in.vz;
  const double* __restrict wx = fin.wx;
  const double* __restrict wy = fin.wy;
  const double* __restrict wz = fin.wz;
  const double* __restrict rad = fin.radius;
  const bool spins = wx != nullptr;
  const double lx = in.lx, ly = in.ly, lz = in.lz;
  const double hx = 0.5 * lx, hy = 0.5 * ly, hz = 0.5 * lz;
  const double ex = in.ex, ey = in.ey, ez = in.ez;
  const double dt = fin.dt;
  constexpr std::uint32_t kChunk = 256;
  alignas(64) double ax[kChunk], ay[kChunk], az[kChunk], bx[kChunk], by[kChunk], bz[kChunk];
  alignas(64) double tix[kChunk], tiy[kChunk], tiz[kChunk], tjx[kChunk], tjy[kChunk], tjz[kChunk];
  std::size_t sliding = 0;
  const std::uint32_t q_end = in.offsets[i_end];
  for (std::uint32_t q0 = in.offsets[i_begin]; q0 < q_end; q0 += kChunk) {
    const std::uint32_t m = std::min(kChunk, q_end - q0);
    const std::uint32_t* __restrict is = in.firsts + q0;
    const std::uint32_t* __restrict js = in.neighbors + q0;
    const double* __restrict rs = in.rsum + q0;
    double* __restrict hist = kW > 0 ? fin.history + std::size_t{q0} * kW : nullptr;
    for (std::uint32_t t0 = 0; t0 < m; t0 += kLanes) {
      // A last, partial group repeats its first pair in the unused lanes, whose results are
      // not kept (the chunk buffers have room for whole groups).
      const std::uint32_t used = std::min(kLanes, m - t0);
      std::uint32_t t[kLanes], a[kLanes], b[kLanes];
      for (std::uint32_t k = 0; k < kLanes; ++k) {
        t[k] = t0 + (k < used ? k : 0);
        a[k] = is[t[k]];
        b[k] = js[t[k]];
      }
      const Lanes dx = minimum_image(gather(x, a) - gather(x, b), lx, hx);
      const Lanes dy = minimum_image(gather(y, a) - gather(y, b), ly, hy);
      const Lanes dz = minimum_image(gather(z, a) - gather(z, b), lz, hz);
      const Lanes d2 = dx * dx + dy * dy + dz * dz;
      const Lanes rsum = gather(rs, t);
      const auto touching = !(d2 >= rsum * rsum);
      const Lanes dist = contact_detail::sqrt_of(d2);
      const Lanes inv = 1.0 / dist;
      const Lanes none{};
      const ContactLanes<Lanes> g{dx * inv,
                                  dy * inv,
                                  dz * inv,
                                  rsum - dist,
                                  gather(vx, a) - gather(vx, b) + ex * dx,
                                  gather(vy, a) - gather(vy, b) + ey * dy,
                                  gather(vz, a) - gather(vz, b) + ez * dz,
                                  spins ? gather(wx, a) : none,
                                  spins ? gather(wy, a) : none,
                                  spins ? gather(wz, a) : none,
                                  spins ? gather(wx, b) : none,
                                  spins ? gather(wy, b) : none,
                                  spins ? gather(wz, b) : none,
                                  gather(rad, a),
                                  gather(rad, b)};
      Lanes h[kW > 0 ? kW : 1];
      for (int s = 0; s < kW; ++s) {
        std::uint32_t slot[kLanes];
        for (std::uint32_t k = 0; k < kLanes; ++k) {
          slot[k] = t[k] * kW + static_cast<std::uint32_t>(s);
        }
        h[s] = gather(hist, slot);
      }
      const LawLanes<Lanes> o = law.evaluate(g, kW > 0 ? h : nullptr, dt);
      const Lanes off = -none;  // -0.0: adds nothing
      put(ax + t0, touching ? o.fx : off);
      put(ay + t0, touching ? o.fy : off);
      put(az + t0, touching ? o.fz : off);
      put(bx + t0, touching ? -o.fx : off);
      put(by + t0, touching ? -o.fy : off);
      put(bz + t0, touching ? -o.fz : off);
      if constexpr (Law::kTorques) {
        put(tix + t0, touching ? o.tix : off);
        put(tiy + t0, touching ? o.tiy : off);
        put(tiz + t0, touching ? o.tiz : off);
        put(tjx + t0, touching ? o.tjx : off);
        put(tjy + t0, touching ? o.tjy : off);
        put(tjz + t0, touching ? o.tjz : off);
      }
      for (int s = 0; s < kW; ++s) {
        h[s] = touching ? h[s] : none;
      }
      const auto slides = touching & o.sliding;
      for (std::uint32_t k = 0; k < used; ++k) {
        for (int s = 0; s < kW; ++s) {
          hist[std::size_t{t0 + k} * kW + s] = h[s][k];
        }
        sliding += slides[k] != 0 ? 1 : 0;
      }
    }
    // In list order, as add_frictional_contacts(): f_j - f is f_j + (-f), bitwise.
    for (std::uint32_t t = 0; t < m; ++t) {
      const std::uint32_t a = is[t], b = js[t];
      out.fx[a] += ax[t];
      out.fy[a] += ay[t];
      out.fz[a] += az[t];
      out.fx[b] += bx[t];
      out.fy[b] += by[t];
      out.fz[b] += bz[t];
      if constexpr (Law::kTorques) {
        out.tx[a] += tix[t];
        out.ty[a] += tiy[t];
        out.tz[a] += tiz[t];
        out.tx[b] += tjx[t];
        out.ty[b] += tjy[t];
        out.tz[b] += tjz[t];
      }
    }
  }
  return sliding;
}

}  // namespace

template <class Law>
DEMCAL_FRICTION_CLONES std::size_t add_frictional_forces(const FrictionalKernelInput& in,
                                                         const Law& law, std::uint32_t i_begin,
                                                         std::uint32_t i_end,
                                                         const FrictionalTargets& out) {
  return frictional_forces(in, law, i_begin, i_end, out);
}

// The 16 laws of with_contact_law().
#define DEMCAL_FRICTIONAL_LAW(N, T, R, W)                                                   \
  template std::size_t add_frictional_forces(                                               \
      const FrictionalKernelInput&, const FrictionalContactLaw<N, T, R, W>&, std::uint32_t, \
      std::uint32_t, const FrictionalTargets&);
#define DEMCAL_FRICTIONAL_LAWS(N, T)              \
  DEMCAL_FRICTIONAL_LAW(N, T, NoLaw, NoLaw)       \
  DEMCAL_FRICTIONAL_LAW(N, T, NoLaw, SdsTwisting) \
  DEMCAL_FRICTIONAL_LAW(N, T, SdsRolling, NoLaw)  \
  DEMCAL_FRICTIONAL_LAW(N, T, SdsRolling, SdsTwisting)
DEMCAL_FRICTIONAL_LAWS(LinearNormal, NoLaw)
DEMCAL_FRICTIONAL_LAWS(LinearNormal, LinearHistoryTangential)
DEMCAL_FRICTIONAL_LAWS(HertzNormal, NoLaw)
DEMCAL_FRICTIONAL_LAWS(HertzNormal, LinearHistoryTangential)
#undef DEMCAL_FRICTIONAL_LAWS
#undef DEMCAL_FRICTIONAL_LAW

}  // namespace demcal::dem::detail
