#pragma once
/// Rubber strain-stiffening, a candidate effect (docs/physics.md §8): the linear normal force
/// becomes Fn = kn g (1 + c (g/Rbar)^m), tangent kn (1 + (m + 1) c (g/Rbar)^m). Modifies the linear
/// normal sub-model (not Hertz). Fields: stiff_c, stiff_m. Config: effects.stiffening.* on the
/// contacts with rubber (configure).
#include "dem/contact/models/normal_linear.hpp"

namespace dem {
class Config;
}

namespace dem::models::stiffening {

inline bool used(const ContactParams& p) { return p.stiff_c > 0.0; }

/// The stiffened response at overlap g > 0 (r: the linear response; kn_lin its kn).
[[gnu::always_inline]] inline void apply(const ContactParams& p, const ContactGeom& geo, double kn_lin,
                                         NormalResponse& r) {
  if (!(geo.g > 0.0)) return;
  const double s = p.stiff_c * std::pow(geo.g / geo.R_eff, p.stiff_m);
  r.Fn = kn_lin * geo.g * (1.0 + s);
  r.kn_tan = kn_lin * (1.0 + (p.stiff_m + 1.0) * s);
}

/// Factor on the linear step stiffness: the tangent stiffening at g = 10 % of Rbar (exactly 1 off).
inline double step_factor(const ContactParams& p) {
  return 1.0 + (p.stiff_m + 1.0) * p.stiff_c * std::pow(0.1, p.stiff_m);
}

/// stiff_c = effects.stiffening.c, stiff_m = effects.stiffening.m on rubber-sand and rubber-rubber
/// contacts when c > 0.
void configure(ContactTable& t, const Config& cfg);

}  // namespace dem::models::stiffening
