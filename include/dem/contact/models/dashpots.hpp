#pragma once
/// Viscous dashpots (docs/physics.md §2 and §8, Cundall & Strack 1979): c = 2 beta sqrt(m* k) in
/// the normal direction (k the tangent normal stiffness) and, while the contact sticks, in the
/// shear direction (k = ks). Fields: beta_n, beta_s. Config: contact.<type>.beta_n / beta_s.
#include <cmath>

#include "dem/contact/contact_types.hpp"

namespace dem {
class Config;
}

namespace dem::models::dashpots {

inline bool used(const ContactParams& p) { return p.beta_n > 0.0 || p.beta_s > 0.0; }

/// The normal force after the normal dashpot (vn > 0: separating).
[[gnu::always_inline]] inline double normal(const ContactParams& p, const ContactGeom& geo, double kn_tan, double vn,
                                            double Fn) {
  if (p.beta_n > 0.0) Fn -= 2.0 * p.beta_n * std::sqrt(geo.m_eff * kn_tan) * vn;
  return Fn;
}

/// Whether the shear dashpot acts (a sticking contact with beta_s > 0).
[[gnu::always_inline]] inline bool shear_on(const ContactParams& p, bool sliding) { return p.beta_s > 0.0 && !sliding; }
/// The shear dashpot coefficient [N s/m].
[[gnu::always_inline]] inline double shear_coefficient(const ContactParams& p, const ContactGeom& geo, double ks) {
  return 2.0 * p.beta_s * std::sqrt(geo.m_eff * ks);
}

/// Damping ratio of the most damped mode for the time step (integrator.hpp max_damping_ratio):
/// zeta = max(beta_n, beta_s sqrt(rot)), st = sqrt(rot), rot = 1 + m R^2 / I.
inline double damping_ratio(const ContactParams& p, double st) { return std::max(p.beta_n, p.beta_s * st); }

/// beta_n, beta_s of every contact type from contact.<type>.beta_n / beta_s.
void configure(ContactTable& t, const Config& cfg);

}  // namespace dem::models::dashpots
