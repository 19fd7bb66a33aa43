#pragma once
/// Inter-particle cohesion, a candidate effect (docs/physics.md §8): a contact that has formed
/// holds in tension down to Fn = -Fc, and the friction limits act on Fn + Fc; Fc = F (constant) +
/// 3/2 pi Gamma Rbar (JKR-type). Fields: cohesion_F, cohesion_gamma. Config: effects.cohesion.*
/// on the particle-particle contacts (configure).
#include "dem/contact/contact_types.hpp"

namespace dem {
class Config;
}

namespace dem::models::cohesion {

inline bool used(const ContactParams& p) { return p.cohesion_F > 0.0 || p.cohesion_gamma > 0.0; }

/// Pull-off force Fc [N] (0 when off).
inline double pull_off_force(const ContactParams& p, double R_eff) {
  return p.cohesion_F + 1.5 * std::numbers::pi * p.cohesion_gamma * R_eff;
}

/// Whether a contact is (still) active. A new contact starts at g > 0; an existing one holds in
/// tension until its linear force kn g falls below -Fc.
inline bool holds(const ContactParams& p, const ContactGeom& geo, bool was_active) {
  if (geo.g > 0.0) return true;
  if (!was_active) return false;
  const double Fc = pull_off_force(p, geo.R_eff);
  return Fc > 0.0 && linear_kn(p.E_star, geo.r_area, geo.L) * geo.g > -Fc;
}

/// cohesion_F = effects.cohesion.F, cohesion_gamma = effects.cohesion.gamma on ss, rs, rr.
void configure(ContactTable& t, const Config& cfg);

}  // namespace dem::models::cohesion
