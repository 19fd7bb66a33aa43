#include "dem/contact/contact_kernel.hpp"

#include <cmath>

#include "dem/core/error.hpp"
#include "dem/particles/particle_store.hpp"

namespace dem {

namespace {
bool has_cohesion(const ContactParams& p) { return p.cohesion_F > 0.0 || p.cohesion_gamma > 0.0; }
}  // namespace

void compute_pair_contacts(const ParticleStore& ps, const ContactTable& table, double dt, PairList& pairs) {
  const std::size_t np = pairs.size();
  const Vec3* x = ps.x.data();
  const Vec3* v = ps.v.data();
  const Vec3* w = ps.w.data();
  const double* R = ps.radius.data();
  const double* m = ps.mass.data();
  const Material* mat = ps.mat.data();
  bool cohesive[kNumContactTypes];
  for (int t = 0; t < kNumContactTypes; ++t) cohesive[t] = has_cohesion(table.type[t]);

  for (std::size_t k = 0; k < np; ++k) {
    const std::int32_t a = pairs.i[k], b = pairs.j[k];
    const Vec3 d = x[b] - x[a];
    const double rsum = R[a] + R[b];
    const double dist2 = d.squaredNorm();
    const ContactType ct = pair_type(mat[a], mat[b]);
    const bool was_active = pairs.active[k] != 0;
    if (dist2 >= rsum * rsum && !(was_active && cohesive[static_cast<int>(ct)])) {
      if (was_active) {
        pairs.active[k] = 0;
        pairs.hist[k] = ContactHistory{};
      }
      continue;
    }
    const ContactParams& p = table[ct];
    const double dist = std::sqrt(dist2);
    if (!(dist > 1e-12 * rsum)) {
      throw NumericalError("particles " + std::to_string(ps.id[a]) + " and " + std::to_string(ps.id[b]) +
                           " have coincident centres (distance " + std::to_string(dist) + " m)");
    }
    ContactGeom geo;
    geo.n = d / dist;
    geo.g = rsum - dist;
    geo.r_area = std::min(R[a], R[b]);
    geo.L = rsum;
    geo.R_eff = R[a] * R[b] / rsum;
    geo.m_eff = m[a] * m[b] / (m[a] + m[b]);
    if (!contact_active(p, geo, was_active)) {
      pairs.active[k] = 0;
      pairs.hist[k] = ContactHistory{};
      continue;
    }
    // Contact point at the middle of the overlap (PFC linear model): branch vectors from i and j.
    const Vec3 ci = (R[a] - 0.5 * geo.g) * geo.n;
    const Vec3 cj = -(R[b] - 0.5 * geo.g) * geo.n;
    ContactKinematics kin;
#ifndef DEM_PEER_SURFACE_LEVER_ARM
    kin.v_rel = (v[b] + w[b].cross(cj)) - (v[a] + w[a].cross(ci));
#else
    // Test build only (tests/peer, CROSSCHECK.md): LAMMPS pair granular's sliding velocity, whose
    // spin part uses the full radii, v_t = v_j - v_i - (R_i w_i + R_j w_j) x n; torque arms stay
    // R - g/2 as in LAMMPS. Never defined in the library build.
    kin.v_rel = (v[b] + w[b].cross(-R[b] * geo.n)) - (v[a] + w[a].cross(R[a] * geo.n));
#endif
    kin.w_rel = w[b] - w[a];
    const ContactOutput out = contact_law(p, geo, kin, dt, pairs.hist[k]);
    pairs.active[k] = 1;
    pairs.F[k] = out.F;
    pairs.Tj[k] = cj.cross(out.F) + out.Mr;
    pairs.Ti[k] = ci.cross(-out.F) - out.Mr;
    pairs.Fn[k] = out.Fn;
    pairs.kn[k] = out.kn;
  }
}

void compute_wall_contacts(const ParticleStore& ps, const WallParams& params, const Walls& walls, double dt,
                           WallContactList& wl, WallSums& sums) {
  for (std::size_t k = 0; k < wl.size(); ++k) {
    const std::int32_t a = wl.p[k];
    const int wk = wl.wall[k];
    const int axis = wk / 2;
    const double sgn = (wk % 2 == 0) ? 1.0 : -1.0;  // normal into the sample
    const double R = ps.radius[a];
    const double gap = sgn * (ps.x[a][axis] - walls.pos[wk]);  // centre distance from the plane
    const ContactParams& p = params[wk];
    const bool was_active = wl.active[k] != 0;
    ContactGeom geo;
    geo.n = Walls::normal(wk);
    geo.g = R - gap;
    geo.r_area = R;  // particle-wall: rbar = R, L = R (SPEC §2)
    geo.L = R;
    geo.R_eff = R;
    geo.m_eff = ps.mass[a];
    if (!contact_active(p, geo, was_active)) {
      if (was_active) {
        wl.active[k] = 0;
        wl.hist[k] = ContactHistory{};
      }
      continue;
    }
    // The wall is side i (n from wall to particle); contact point in the middle of the overlap.
    const Vec3 cj = -(R - 0.5 * geo.g) * geo.n;
    Vec3 v_wall = Vec3::Zero();
    v_wall[axis] = walls.vel[wk];
    ContactKinematics kin;
    kin.v_rel = ps.v[a] + ps.w[a].cross(cj) - v_wall;
    kin.w_rel = ps.w[a];
    const ContactOutput out = contact_law(p, geo, kin, dt, wl.hist[k]);
    wl.active[k] = 1;
    wl.F[k] = out.F;
    wl.T[k] = cj.cross(out.F) + out.Mr;
    wl.Fn[k] = out.Fn;
    wl.kn[k] = out.kn;
    for (int c = 0; c < 3; ++c) sums.force[wk][c].add(-out.F[c]);
    sums.kn[wk].add(out.kn);
    sums.contacts[wk].add(1.0);
  }
}

void build_wall_list(const ParticleStore& ps, const Walls& walls, double skin, WallContactList& out) {
  out.clear();
  for (std::size_t a = 0; a < ps.n_owned(); ++a) {
    for (int wk = 0; wk < kNumWalls; ++wk) {
      const int axis = wk / 2;
      const double sgn = (wk % 2 == 0) ? 1.0 : -1.0;
      const double gap = sgn * (ps.x[a][axis] - walls.pos[wk]);
      if (gap < ps.radius[a] + skin) {
        out.p.push_back(static_cast<std::int32_t>(a));
        out.wall.push_back(static_cast<std::uint8_t>(wk));
      }
    }
  }
  out.resize_results();
}

}  // namespace dem
