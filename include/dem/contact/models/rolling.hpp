#pragma once
/// Rolling resistance of the paper (docs/physics.md §2, eqs 2-5): an incremental rolling spring of
/// stiffness kr = ks Rbar^2 on the bending rotation (the twist about n is free), capped at
/// mu_r Rbar times the normal load. Base sub-model; the SIMD kernel evaluates it too. Field: mu_r.
#include "dem/contact/contact_types.hpp"

namespace dem::models::rolling {

inline bool used(const ContactParams& p) { return p.mu_r > 0.0; }

/// Updates h.Mr from the relative spin w_rel (zero when off).
[[gnu::always_inline]] inline void update(const ContactParams& p, const ContactGeom& geo, const Vec3& w_rel, double ks,
                                          double Fn_slip, double dt, ContactHistory& h) {
  if (!used(p)) {
    h.Mr.setZero();
    return;
  }
  const double nx = geo.n.x(), ny = geo.n.y(), nz = geo.n.z();
  const double wx = w_rel.x(), wy = w_rel.y(), wz = w_rel.z();
  const double wn = wx * nx + wy * ny + wz * nz;
  double mx = h.Mr.x(), my = h.Mr.y(), mz = h.Mr.z();
  detail::rotate_onto_plane_s(mx, my, mz, nx, ny, nz);
  const double krdt = ks * geo.R_eff * geo.R_eff * dt;
  mx -= krdt * (wx - wn * nx);
  my -= krdt * (wy - wn * ny);
  mz -= krdt * (wz - wn * nz);
  detail::cap_s(mx, my, mz, p.mu_r * geo.R_eff * Fn_slip);
  h.Mr = Vec3(mx, my, mz);
}

}  // namespace dem::models::rolling
