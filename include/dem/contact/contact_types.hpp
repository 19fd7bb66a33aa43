#pragma once
/// The data of a contact law (docs/physics.md §2): the parameter set of one contact type and the
/// table of them, a contact's stored history, its geometry and kinematics as seen from i, and
/// what the law returns; with the small vector helpers every sub-model shares.
///
/// Conventions (docs/physics.md §2.3): for a pair (i, j) with i the LOWER global id (for a
/// wall contact, i is the wall), n points from i to j; every force and moment returned acts on j,
/// its opposite on i. All arithmetic is done from i's side, so the same pair gives the same bits
/// whichever particle a rank visits first and whichever rank computes it.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>

#include "dem/core/types.hpp"

namespace dem {

class Config;

/// Normal force model. Linear is the paper's; HertzMindlin is a candidate effect (docs/physics.md §8).
enum class NormalModel : std::uint8_t { Linear = 0, HertzMindlin = 1 };

/// Parameters of one contact type (Table 2 plus the optional sub-models), grouped by the sub-model
/// that owns them (include/dem/contact/models/; contact_parts.hpp lists every field with its owner,
/// and tests/unit/test_contact_parts.cpp fails on a field that no evaluating path reads).
struct ContactParams {
  double E_star = 1e8;  ///< linear: effective modulus E* [Pa] (deformability method)
  double kappa = 1.0;   ///< linear: kn/ks
  double mu = 0.0;      ///< sliding: friction coefficient
  double mu_r = 0.0;    ///< rolling: rolling friction (0: no rolling resistance)
  double beta_n = 0.0;  ///< dashpots: normal, fraction of critical (optional)
  double beta_s = 0.0;  ///< dashpots: shear, fraction of critical (optional)
  // ---- candidate effects (docs/physics.md §8), off by default
  NormalModel normal = NormalModel::Linear;  ///< hertz: the normal model in use
  double hz_E_eff = 0.0;  ///< hertz: Hertz-Mindlin effective modulus E_eff [Pa]
  double hz_G_eff = 0.0;  ///< hertz: Hertz-Mindlin effective shear modulus G_eff [Pa]
  double stiff_c = 0.0;   ///< stiffening: Fn = kn g (1 + c (g/Rbar)^m)
  double stiff_m = 1.0;   ///< stiffening: the exponent m
  double cohesion_F = 0.0;       ///< cohesion: constant pull-off force Fc [N]
  double cohesion_gamma = 0.0;   ///< cohesion: JKR-type surface energy, Fc = 3/2 pi Gamma Rbar [J/m^2]
};

/// Parameter table: one ContactParams per contact type (Table 2 columns).
struct ContactTable {
  std::array<ContactParams, kNumContactTypes> type{};
  const ContactParams& operator[](ContactType t) const { return type[static_cast<int>(t)]; }
  ContactParams& operator[](ContactType t) { return type[static_cast<int>(t)]; }
  /// Table 2 (plus effects) from the config keys contact.<ss|rs|rr|wall>.*.
  static ContactTable from_config(const Config& cfg);
};

/// "contact.<ss|rs|rr|wall>." of a contact type: the prefix of its config keys.
std::string contact_key_prefix(ContactType c);

/// Stored history of one contact (docs/physics.md §2.8).
struct ContactHistory {
  Vec3 Fs = Vec3::Zero();  ///< shear force on j [N]
  Vec3 Mr = Vec3::Zero();  ///< rolling moment on j [N m]
};

/// Geometry of one contact as seen from i.
struct ContactGeom {
  Vec3 n;          ///< unit normal from i to j
  double g;        ///< overlap [m] (> 0 in contact)
  double r_area;   ///< rbar of the deformability method: min(R1, R2) (wall: R)
  double L;        ///< R1 + R2 (wall: R)
  double R_eff;    ///< Rbar = R1 R2 / (R1 + R2) (eq 4; wall: R)
  double m_eff;    ///< m* = m1 m2 / (m1 + m2) (wall: m), for dashpots
};

/// Relative motion of j's contact point with respect to i's.
struct ContactKinematics {
  Vec3 v_rel;  ///< velocity of j's contact point minus i's [m/s]
  Vec3 w_rel;  ///< w_j - w_i [rad/s]
};

/// What the law returns.
struct ContactOutput {
  Vec3 F;          ///< total force on j (normal + shear + dashpots) [N]
  Vec3 Mr;         ///< rolling moment on j [N m]
  double Fn;       ///< elastic normal force magnitude (signed: < 0 only with cohesion) [N]
  double kn;       ///< tangent normal stiffness dFn/dg [N/m] (servo gain, time step)
  bool sliding;    ///< |Fs| reached mu Fn this step
};

/// Linear normal stiffness of the deformability method: kn = E* pi rbar^2 / L (docs/physics.md §2).
/// Evaluated as E* pi rbar^2 x (1/L): the pair kernels share the reciprocal of L = R1 + R2 with
/// Rbar = R1 R2 x (1/L) (one division instead of two per contact), and every path (scalar, SIMD,
/// walls, time step) uses this same expression, so they agree bit for bit.
inline double linear_kn(double E_star, double r_area, double L) {
  return E_star * std::numbers::pi * r_area * r_area * (1.0 / L);
}

/// Rotate a stored tangential vector onto the plane normal to n, keeping its magnitude (docs/physics.md §2).
inline void rotate_onto_plane(Vec3& a, const Vec3& n) {
  const double a2 = a.squaredNorm();
  if (a2 == 0.0) return;
  const Vec3 p = a - a.dot(n) * n;
  const double p2 = p.squaredNorm();
  a = p2 > 0.0 ? Vec3(p * std::sqrt(a2 / p2)) : Vec3(Vec3::Zero());
}

/// Scale a vector down to magnitude `limit` if it exceeds it; returns true when it did.
inline bool cap_magnitude(Vec3& a, double limit) {
  const double a2 = a.squaredNorm();
  if (a2 > limit * limit) {
    a *= (limit > 0.0 ? limit / std::sqrt(a2) : 0.0);
    return true;
  }
  return false;
}

namespace detail {
/// Rotate (ax, ay, az) onto the plane normal to n keeping its magnitude (scalar form of
/// rotate_onto_plane, for the kernels).
[[gnu::always_inline]] inline void rotate_onto_plane_s(double& ax, double& ay, double& az, double nx, double ny,
                                                        double nz) {
  const double a2 = ax * ax + ay * ay + az * az;
  if (a2 == 0.0) return;
  const double an = ax * nx + ay * ny + az * nz;
  const double px = ax - an * nx, py = ay - an * ny, pz = az - an * nz;
  const double p2 = px * px + py * py + pz * pz;
  if (p2 > 0.0) {
    const double s = std::sqrt(a2 / p2);
    ax = px * s;
    ay = py * s;
    az = pz * s;
  } else {
    ax = ay = az = 0.0;
  }
}
/// Cap the magnitude of (ax, ay, az) at limit; true when it was capped.
[[gnu::always_inline]] inline bool cap_s(double& ax, double& ay, double& az, double limit) {
  const double a2 = ax * ax + ay * ay + az * az;
  if (a2 > limit * limit) {
    const double s = limit > 0.0 ? limit / std::sqrt(a2) : 0.0;
    ax *= s;
    ay *= s;
    az *= s;
    return true;
  }
  return false;
}
}  // namespace detail

}  // namespace dem
