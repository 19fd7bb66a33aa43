#pragma once
/// Hertz-Mindlin normal force, a candidate effect (docs/physics.md §8; Hertz 1882, Mindlin 1949):
/// Fn = 4/3 E_eff sqrt(Rbar) g^1.5, tangent stiffness 2 E_eff sqrt(Rbar g), tangential stiffness
/// kt = 8 G_eff sqrt(Rbar g). Replaces the linear normal sub-model where it is on.
/// Fields: normal, hz_E_eff, hz_G_eff. Config: effects.hertz.* (configure).
#include "dem/contact/models/normal_linear.hpp"

namespace dem {
class Config;
}

namespace dem::models::hertz {

inline bool used(const ContactParams& p) { return p.normal == NormalModel::HertzMindlin; }

[[gnu::always_inline]] inline NormalResponse force(const ContactParams& p, const ContactGeom& geo) {
  const double a = std::sqrt(geo.R_eff * std::max(geo.g, 0.0));
  return {4.0 / 3.0 * p.hz_E_eff * a * std::max(geo.g, 0.0), 2.0 * p.hz_E_eff * a, 8.0 * p.hz_G_eff * a};
}

/// Tangent stiffness for the critical time step: 2 E_eff sqrt(Rbar g) at g = 1 % of Rbar.
inline double step_stiffness(const ContactParams& p, double R1, double R2, bool wall) {
  const double rb = wall ? R1 : R1 * R2 / (R1 + R2);
  return 2.0 * p.hz_E_eff * rb * 0.1;
}

/// Effective moduli of every contact type from effects.hertz.* when effects.hertz.enabled:
/// 1/E* = sum (1 - nu^2)/E, 1/G* = sum 2 (2 - nu)(1 + nu)/E over the two bodies (a rigid wall adds
/// nothing).
void configure(ContactTable& t, const Config& cfg);

}  // namespace dem::models::hertz
