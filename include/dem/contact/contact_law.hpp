#pragma once
/// The contact law (docs/physics.md §2, paper eqs 1-5) composed from its sub-models
/// (include/dem/contact/models/, one file each, the way LAMMPS's pair granular composes normal,
/// damping, tangential and rolling sub-models): a normal force (linear, Hertz-Mindlin, the
/// stiffening of the linear one), cohesion, dashpots, the sliding spring and the rolling spring.
/// One parameter set per contact type (ContactTable, contact_types.hpp); particle-particle and
/// particle-wall contacts use the same law, only the geometry differs. The optional sub-models
/// (contact_parts.hpp: uses_options) are the candidate effects of the closed loop
/// (docs/physics.md §8), each off by default.
#include "dem/contact/contact_parts.hpp"
#include "dem/contact/contact_types.hpp"
#include "dem/contact/models/cohesion.hpp"
#include "dem/contact/models/dashpots.hpp"
#include "dem/contact/models/hertz.hpp"
#include "dem/contact/models/normal_linear.hpp"
#include "dem/contact/models/rolling.hpp"
#include "dem/contact/models/sliding.hpp"
#include "dem/contact/models/stiffening.hpp"

namespace dem {

/// Whether a contact is (still) active: g > 0, or held in tension by cohesion.
inline bool contact_active(const ContactParams& p, const ContactGeom& geo, bool was_active) {
  return models::cohesion::holds(p, geo, was_active);
}

/// The law: normal force (eq 1), incremental shear with slip (eq 1), rolling moment (eqs 2-5),
/// and the optional sub-models (Options = true). Updates the history h in place. Call only for
/// active contacts. With Options = false the optional parts are compiled out (the paper's law,
/// the same arithmetic bit for bit as the SIMD kernel).
template <bool Options = true>
[[gnu::always_inline]] inline ContactOutput contact_law(const ContactParams& p, const ContactGeom& geo,
                                                         const ContactKinematics& kin, double dt, ContactHistory& h) {
  // Written component by component: this is the hot loop of the solver.
  ContactOutput out;
  const double nx = geo.n.x(), ny = geo.n.y(), nz = geo.n.z();
  // ---- normal force: linear (eq 1, deformability method), or Hertz-Mindlin, or stiffened linear
  const double kn_lin = linear_kn(p.E_star, geo.r_area, geo.L);
  models::NormalResponse nr;
  if (Options && models::hertz::used(p)) {
    nr = models::hertz::force(p, geo);
  } else {
    nr = models::linear_normal::force(p, kn_lin, geo.g);
    if (Options && models::stiffening::used(p)) models::stiffening::apply(p, geo, kn_lin, nr);
  }
  // ---- cohesion: the friction limits see Fn + Fc
  const double Fc = (Options && models::cohesion::used(p)) ? models::cohesion::pull_off_force(p, geo.R_eff) : 0.0;
  const double Fn_slip = std::max(nr.Fn + Fc, 0.0);

  // ---- normal dashpot; no tension beyond the pull-off force
  const double vx = kin.v_rel.x(), vy = kin.v_rel.y(), vz = kin.v_rel.z();
  const double vn = vx * nx + vy * ny + vz * nz;  // > 0: separating
  double Fn_tot = nr.Fn;
  if (Options) {
    Fn_tot = models::dashpots::normal(p, geo, nr.kn_tan, vn, Fn_tot);
    Fn_tot = std::max(Fn_tot, -Fc);
  }

  // ---- sliding spring (eq 1, incremental) and the shear dashpot while it sticks
  const double vtx = vx - vn * nx, vty = vy - vn * ny, vtz = vz - vn * nz;
  out.sliding = models::sliding::update(p, nx, ny, nz, vtx, vty, vtz, nr.ks, Fn_slip, dt, h);
  double ftx = h.Fs.x(), fty = h.Fs.y(), ftz = h.Fs.z();
  if (Options && models::dashpots::shear_on(p, out.sliding)) {
    const double c = models::dashpots::shear_coefficient(p, geo, nr.ks);
    ftx -= c * vtx;
    fty -= c * vty;
    ftz -= c * vtz;
  }

  // ---- rolling spring (eqs 2-5)
  models::rolling::update(p, geo, kin.w_rel, nr.ks, Fn_slip, dt, h);
  out.F = Vec3(Fn_tot * nx + ftx, Fn_tot * ny + fty, Fn_tot * nz + ftz);
  out.Mr = h.Mr;
  out.Fn = nr.Fn;
  out.kn = nr.kn_tan;
  return out;
}

/// Geometry of a sphere-sphere pair seen from i (the lower id). Returns the centre distance
/// squared test result via geo.g (may be <= 0).
inline ContactGeom sphere_sphere_geom(const Vec3& xi, const Vec3& xj, double Ri, double Rj, double mi, double mj,
                                      double& dist) {
  ContactGeom geo;
  const Vec3 d = xj - xi;
  dist = d.norm();
  geo.n = d / dist;
  geo.g = Ri + Rj - dist;
  geo.r_area = std::min(Ri, Rj);
  geo.L = Ri + Rj;
  geo.R_eff = Ri * Rj * (1.0 / (Ri + Rj));  // eq 4, as in the pair kernels
  geo.m_eff = mi * mj / (mi + mj);
  return geo;
}

}  // namespace dem
