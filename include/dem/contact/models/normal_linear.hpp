#pragma once
/// Linear normal force of the paper (docs/physics.md §2, eq 1): Fn = kn g with the deformability
/// method's kn = E* pi rbar^2 / L, and the tangential stiffness ks = kn / kappa. Base sub-model:
/// always on unless a normal model replaces it (hertz.hpp); the SIMD kernel evaluates it too.
/// Fields: E_star, kappa.
#include "dem/contact/contact_types.hpp"

namespace dem::models {

/// What a normal sub-model gives the law: the elastic normal force, its tangent stiffness dFn/dg
/// (servo gain, dashpots) and the tangential spring stiffness.
struct NormalResponse {
  double Fn;      ///< elastic normal force [N]
  double kn_tan;  ///< tangent normal stiffness [N/m]
  double ks;      ///< tangential stiffness [N/m]
};

namespace linear_normal {

/// Eq 1 at overlap g, kn_lin = linear_kn(E*, rbar, L).
[[gnu::always_inline]] inline NormalResponse force(const ContactParams& p, double kn_lin, double g) {
  // kappa = kn/ks (docs/physics.md §2); a product with 1/kappa, as in the SIMD kernel
  return {kn_lin * g, kn_lin, kn_lin * (1.0 / p.kappa)};
}

/// Normal stiffness for the critical time step (docs/physics.md §3) of a contact of radii R1, R2
/// (a wall: R1 = R2 = R).
inline double step_stiffness(const ContactParams& p, double R1, double R2, bool wall) {
  return wall ? linear_kn(p.E_star, R1, R1) : linear_kn(p.E_star, std::min(R1, R2), R1 + R2);
}

}  // namespace linear_normal
}  // namespace dem::models
