#include "demcal/dem/contact_model.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <utility>

#include "demcal/dem/particles.hpp"

namespace demcal::dem {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Appends the pieces to s (no temporaries of "literal" + std::string).
template <class... Pieces>
void append(std::string& s, const Pieces&... pieces) {
  (s.append(std::string_view(pieces)), ...);
}

// The names of an enum's values, in the order of its enumerators.
constexpr std::array<std::string_view, 2> kNormalNames{"linear", "hertz"};
constexpr std::array<std::string_view, 2> kTangentialNames{"none", "linear_history"};
constexpr std::array<std::string_view, 2> kSdsNames{"none", "sds"};

template <class Law, std::size_t N>
bool parse_name(std::string_view name, const std::array<std::string_view, N>& names,
                const char* what, Law* law, std::string* error) {
  for (std::size_t k = 0; k < N; ++k) {
    if (names[k] == name) {
      *law = static_cast<Law>(k);
      return true;
    }
  }
  if (error) {
    error->clear();
    append(*error, "unknown ", what, " law '", name, "': expected one of");
    for (std::size_t k = 0; k < N; ++k) {
      append(*error, k == 0 ? " " : ", ", names[k]);
    }
  }
  return false;
}

// Shortest decimal that reads back as the same double (so that LAMMPS gets the same numbers).
std::string number(double v) {
  std::array<char, 32> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return std::string(buf.data(), r.ptr);
}

bool finite_at_least(double v, double lo) {
  return std::isfinite(v) && v >= lo;
}

// The symmetric 2x2 matrix [[p, s], [s, q]]'s largest eigenvalue.
double largest_eigenvalue(double p, double q, double s) {
  const double h = 0.5 * (p - q);
  return 0.5 * (p + q) + std::sqrt(h * h + s * s);
}

// The modes of one pair of solid spheres (radii a_i, a_j): the largest squared angular frequency
// with its mode, and the largest dashpot rate (docs/theory.md, "Contact laws", time step).
struct PairModes {
  double omega2;
  const char* mode;
  double damping_rate;
};

PairModes pair_modes(const Material& m, const ContactModel& c, double ai, double aj) {
  const double mi = m.density * sphere_volume(ai), mj = m.density * sphere_volume(aj);
  const double inv_ii = 1.0 / (0.4 * mi * ai * ai), inv_ij = 1.0 / (0.4 * mj * aj * aj);
  const double inv_m = 1.0 / mi + 1.0 / mj;
  const double a = ai * aj / (ai + aj);  // a_ij
  PairModes out{};
  // Normal: k_n / m_ij, with k_n the Hertz tangent stiffness at the largest expected overlap.
  out.omega2 = normal_stiffness(m, c, a) * inv_m;
  out.mode = "normal";
  out.damping_rate = m.damping * inv_m;
  auto take = [&out](double omega2, const char* mode) {
    if (omega2 > out.omega2) {
      out.omega2 = omega2;
      out.mode = mode;
    }
  };
  // Tangential and rolling, coupled: xi'' = -B K xi for xi = (slip, rolling displacement) along
  // one tangent, B the inverse mass matrix of the contact point's slip and rolling velocities.
  const double bt = inv_m + ai * ai * inv_ii + aj * aj * inv_ij;
  const double br = a * a * (inv_ii + inv_ij);
  const double bc = -a * (ai * inv_ii - aj * inv_ij);
  const bool t = c.tangential != TangentialLaw::kNone, r = c.rolling != RollingLaw::kNone;
  const double kt = t ? c.tangential_stiffness_ratio * m.stiffness : 0.0;
  const double kr = r ? c.rolling_stiffness : 0.0;
  take(largest_eigenvalue(kt * bt, kr * br, std::sqrt(kt * kr) * bc),
       kt * bt >= kr * br ? "tangential" : "rolling");
  const double gt = t ? c.tangential_damping_ratio * m.damping : 0.0;
  const double gr = r ? c.rolling_damping : 0.0;
  out.damping_rate =
      std::max(out.damping_rate, largest_eigenvalue(gt * bt, gr * br, std::sqrt(gt * gr) * bc));
  // Twisting: psi'' = -k_tw (1/I_i + 1/I_j) psi.
  if (c.twisting != TwistingLaw::kNone) {
    take(c.twisting_stiffness * (inv_ii + inv_ij), "twisting");
    out.damping_rate = std::max(out.damping_rate, c.twisting_damping * (inv_ii + inv_ij));
  }
  return out;
}

}  // namespace

std::string_view law_name(NormalLaw law) {
  return kNormalNames.at(static_cast<std::size_t>(law));
}
std::string_view law_name(TangentialLaw law) {
  return kTangentialNames.at(static_cast<std::size_t>(law));
}
std::string_view law_name(RollingLaw law) {
  return kSdsNames.at(static_cast<std::size_t>(law));
}
std::string_view law_name(TwistingLaw law) {
  return kSdsNames.at(static_cast<std::size_t>(law));
}

bool parse_law(std::string_view name, NormalLaw* law, std::string* error) {
  return parse_name(name, kNormalNames, "normal", law, error);
}
bool parse_law(std::string_view name, TangentialLaw* law, std::string* error) {
  return parse_name(name, kTangentialNames, "tangential", law, error);
}
bool parse_law(std::string_view name, RollingLaw* law, std::string* error) {
  return parse_name(name, kSdsNames, "rolling", law, error);
}
bool parse_law(std::string_view name, TwistingLaw* law, std::string* error) {
  return parse_name(name, kSdsNames, "twisting", law, error);
}

bool ContactModel::is_valid(std::string* error) const {
  auto check = [error](const char* key, double v, double lo, bool strict) {
    if (finite_at_least(v, lo) && !(strict && v == lo)) {
      return true;
    }
    if (error) {
      error->clear();
      append(*error, "contact.", key, " = ", number(v), ": expected a finite value ",
             strict ? "> " : ">= ", number(lo));
    }
    return false;
  };
  if (normal == NormalLaw::kHertz &&
      !(check("hertz_modulus", hertz_modulus, 0.0, true) &&
        check("hertz_overlap_limit", hertz_overlap_limit, 0.0, true))) {
    return false;
  }
  if (tangential == TangentialLaw::kLinearHistory &&
      !(check("tangential_stiffness_ratio", tangential_stiffness_ratio, 0.0, true) &&
        check("tangential_damping_ratio", tangential_damping_ratio, 0.0, false) &&
        check("friction", friction, 0.0, false))) {
    return false;
  }
  // A spring-dashpot-slider: "<law>_stiffness" > 0, "<law>_damping" and "<law>_friction" >= 0.
  auto sds = [&check](const char* law, double k, double gamma, double mu) {
    const std::string l(law);
    return check((l + "_stiffness").c_str(), k, 0.0, true) &&
           check((l + "_damping").c_str(), gamma, 0.0, false) &&
           check((l + "_friction").c_str(), mu, 0.0, false);
  };
  if (rolling == RollingLaw::kSds &&
      !sds("rolling", rolling_stiffness, rolling_damping, rolling_friction)) {
    return false;
  }
  if (twisting == TwistingLaw::kSds &&
      !sds("twisting", twisting_stiffness, twisting_damping, twisting_friction)) {
    return false;
  }
  return true;
}

double hertz_modulus(double youngs_modulus, double poisson_ratio) {
  const double factor = (1 - poisson_ratio * poisson_ratio) / youngs_modulus;
  return (4.0 / 3.0) * (1 / (factor + factor));
}

std::string describe(const ContactModel& c) {
  std::string s;
  append(s, "normal=", law_name(c.normal));
  if (c.normal == NormalLaw::kHertz) {
    append(s, "(k_h=", number(c.hertz_modulus), ",overlap_limit=", number(c.hertz_overlap_limit),
           ")");
  }
  append(s, " tangential=", law_name(c.tangential));
  if (c.tangential != TangentialLaw::kNone) {
    append(s, "(k_t/k=", number(c.tangential_stiffness_ratio),
           ",gamma_t/gamma=", number(c.tangential_damping_ratio), ",mu=", number(c.friction), ")");
  }
  append(s, " rolling=", law_name(c.rolling));
  if (c.rolling != RollingLaw::kNone) {
    append(s, "(k_r=", number(c.rolling_stiffness), ",gamma_r=", number(c.rolling_damping),
           ",mu_r=", number(c.rolling_friction), ")");
  }
  append(s, " twisting=", law_name(c.twisting));
  if (c.twisting != TwistingLaw::kNone) {
    append(s, "(k_tw=", number(c.twisting_stiffness), ",gamma_tw=", number(c.twisting_damping),
           ",mu_tw=", number(c.twisting_friction), ")");
  }
  return s;
}

std::string lammps_pair_coeff(const Material& m, const ContactModel& c) {
  std::string s;
  if (c.normal == NormalLaw::kHertz) {
    append(s, "hertz ", number(c.hertz_modulus));
  } else {
    append(s, "hooke ", number(m.stiffness));
  }
  append(s, " ", number(m.damping), " damping velocity");
  if (c.tangential == TangentialLaw::kLinearHistory) {
    append(s, " tangential linear_history ", number(c.tangential_stiffness_ratio * m.stiffness),
           " ", number(c.tangential_damping_ratio), " ", number(c.friction));
  } else {
    append(s, " tangential linear_nohistory 0 0");
  }
  if (c.rolling == RollingLaw::kSds) {
    append(s, " rolling sds ", number(c.rolling_stiffness), " ", number(c.rolling_damping), " ",
           number(c.rolling_friction));
  }
  if (c.twisting == TwistingLaw::kSds) {
    append(s, " twisting sds ", number(c.twisting_stiffness), " ", number(c.twisting_damping), " ",
           number(c.twisting_friction));
  }
  if (m.clip_attraction) {
    append(s, " limit_damping");
  }
  return s;
}

double normal_stiffness(const Material& m, const ContactModel& c, double a_ij) {
  return c.normal == NormalLaw::kHertz
             ? 1.5 * c.hertz_modulus * a_ij * std::sqrt(c.hertz_overlap_limit)
             : m.stiffness;
}

ContactTimeStep contact_time_step(const Material& m, const ContactModel& c, double r_min,
                                  double r_max) {
  if (c.is_linear_frictionless()) {
    // The frictionless engine's policy, exactly: its records and programmes are scaled with it.
    const TimeStepLimits l = time_step_limits(m, r_min);
    return {pair_oscillator(m, r_min, r_min).omega0,
            "normal",
            l.contact_time_smallest,
            l.default_dt,
            l.stability_limit,
            l.damping_limit};
  }
  // Every frequency falls as both radii grow by one factor, so the fastest pair holds an r_min
  // sphere; its partner is scanned on a geometric grid from r_min to r_max.
  constexpr int kGrid = 64;
  PairModes fastest{0.0, "normal", 0.0};
  const double ratio = r_max > r_min ? r_max / r_min : 1.0;
  for (int g = 0; g <= kGrid; ++g) {
    const double r = g == kGrid ? std::max(r_min, r_max) : r_min * std::pow(ratio, g / 64.0);
    const PairModes p = pair_modes(m, c, r_min, r);
    if (p.omega2 > fastest.omega2) {
      fastest.omega2 = p.omega2;
      fastest.mode = p.mode;
    }
    fastest.damping_rate = std::max(fastest.damping_rate, p.damping_rate);
    if (ratio == 1.0) {
      break;
    }
  }
  ContactTimeStep t{};
  t.omega_max = std::sqrt(fastest.omega2);
  t.fastest_mode = fastest.mode;
  t.contact_time = std::numbers::pi / t.omega_max;
  t.default_dt = t.contact_time / 50.0;
  t.stability_limit = 2.0 / t.omega_max;
  t.damping_limit = fastest.damping_rate > 0.0 ? 2.0 / fastest.damping_rate : kInf;
  return t;
}

bool check_contact_time_step(const Material& m, const ContactModel& c, double r_min, double r_max,
                             double dt, std::string* error) {
  const ContactTimeStep t = contact_time_step(m, c, r_min, r_max);
  std::ostringstream os;
  if (!(std::isfinite(dt) && dt > 0.0)) {
    os << "time step dt = " << dt << ": expected a finite value > 0";
  } else if (dt > t.damping_limit) {
    os << "time step dt = " << dt << " is above the explicit-damping limit " << t.damping_limit
       << " of the contact model (default " << t.default_dt << ")";
  } else if (dt > t.stability_limit) {
    os << "time step dt = " << dt
       << " is above the Verlet stability limit 2 / omega = " << t.stability_limit
       << " of the fastest (" << t.fastest_mode << ") mode (default " << t.default_dt << ")";
  } else {
    return true;
  }
  if (error) {
    *error = os.str();
  }
  return false;
}

}  // namespace demcal::dem
