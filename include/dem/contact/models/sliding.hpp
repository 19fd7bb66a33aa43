#pragma once
/// Incremental tangential spring with Coulomb slip (docs/physics.md §2, eq 1): the stored shear
/// force is rotated onto the tangent plane, decremented by ks dDelta_s, and capped at mu times the
/// normal load. Base sub-model; the SIMD kernel evaluates it too. Field: mu.
#include "dem/contact/contact_types.hpp"

namespace dem::models::sliding {

/// Updates h.Fs from the tangential velocity (vtx, vty, vtz); returns whether it slid (|Fs| reached
/// mu Fn_slip).
[[gnu::always_inline]] inline bool update(const ContactParams& p, double nx, double ny, double nz, double vtx,
                                          double vty, double vtz, double ks, double Fn_slip, double dt,
                                          ContactHistory& h) {
  double fsx = h.Fs.x(), fsy = h.Fs.y(), fsz = h.Fs.z();
  detail::rotate_onto_plane_s(fsx, fsy, fsz, nx, ny, nz);
  const double ksdt = ks * dt;
  fsx -= ksdt * vtx;
  fsy -= ksdt * vty;
  fsz -= ksdt * vtz;
  const bool slid = detail::cap_s(fsx, fsy, fsz, p.mu * Fn_slip);
  h.Fs = Vec3(fsx, fsy, fsz);
  return slid;
}

}  // namespace dem::models::sliding
