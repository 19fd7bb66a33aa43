#include "dem/contact/contact_kernel.hpp"

#include <cmath>
#include <algorithm>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "dem/core/error.hpp"
#include "dem/particles/particle_store.hpp"

namespace dem {

namespace detail {
SimdLevel cpu_simd_level();
std::size_t pair_loop_simd(SimdLevel level, ParticleStore& ps, const ContactTable& table, double dt, PairList& pairs,
                           bool store);
}  // namespace detail

namespace {

SimdLevel g_simd_cap = SimdLevel::Avx512vl;

[[noreturn]] void coincident(const ParticleStore& ps, std::int32_t a, std::int32_t b, double dist) {
  throw NumericalError("particles " + std::to_string(ps.id[a]) + " and " + std::to_string(ps.id[b]) +
                       " have coincident centres (distance " + std::to_string(dist) + " m)");
}

template <bool Options>
void pair_loop(ParticleStore& ps, const ContactTable& table, double dt, PairList& pairs, std::size_t first, bool store) {
  const std::size_t np = pairs.size();
  const Vec3* __restrict x = ps.x.data();
  const Vec3* __restrict v = ps.v.data();
  const Vec3* __restrict w = ps.w.data();
  const double* __restrict R = ps.radius.data();
  const double* __restrict m = ps.mass.data();
  Vec3* __restrict f = ps.f.data();
  Vec3* __restrict t = ps.t.data();
  const std::int32_t* __restrict pi = pairs.i.data();
  const std::int32_t* __restrict pj = pairs.j.data();
  ContactHistory* __restrict hist = pairs.hist.data();
  std::uint8_t* __restrict active = pairs.active.data();
  Vec3* __restrict pF = pairs.F.data();
  double* __restrict pFn = pairs.Fn.data();
  const std::uint8_t* __restrict ptype = pairs.type.data();
  bool cohesive[kNumContactTypes];
  for (int c = 0; c < kNumContactTypes; ++c) cohesive[c] = Options && models::cohesion::used(table.type[c]);

  for (std::size_t k = first; k < np; ++k) {
    const std::int32_t a = pi[k], b = pj[k];
    const double dx = x[b].x() - x[a].x(), dy = x[b].y() - x[a].y(), dz = x[b].z() - x[a].z();
    const double Ra = R[a], Rb = R[b];
    const double rsum = Ra + Rb;
    const double dist2 = dx * dx + dy * dy + dz * dz;
    const ContactType ct = static_cast<ContactType>(ptype[k]);
    const bool was_active = active[k] != 0;
    if (dist2 >= rsum * rsum && !(Options && was_active && cohesive[static_cast<int>(ct)])) {
      if (was_active) {
        active[k] = 0;
        hist[k] = ContactHistory{};
      }
      continue;
    }
    const ContactParams& p = table[ct];
    const double dist = std::sqrt(dist2);
    if (!(dist > 1e-12 * rsum)) coincident(ps, a, b, dist);
    const double inv = 1.0 / dist;
    ContactGeom geo;
    const double nx = dx * inv, ny = dy * inv, nz = dz * inv;
    geo.n = Vec3(nx, ny, nz);
    geo.g = rsum - dist;
    geo.r_area = std::min(Ra, Rb);
    geo.L = rsum;
    geo.R_eff = Ra * Rb * (1.0 / rsum);  // eq 4; 1/rsum shared with kn (linear_kn)
    geo.m_eff = Options ? m[a] * m[b] / (m[a] + m[b]) : 0.0;
    if (Options && !contact_active(p, geo, was_active)) {
      active[k] = 0;
      hist[k] = ContactHistory{};
      continue;
    }
    // Contact point at the middle of the overlap (PFC linear model): branch vectors from i and j.
    const double la = Ra - 0.5 * geo.g, lb = -(Rb - 0.5 * geo.g);
    const double cix = la * nx, ciy = la * ny, ciz = la * nz;
    const double cjx = lb * nx, cjy = lb * ny, cjz = lb * nz;
    const Vec3& wa = w[a];
    const Vec3& wb = w[b];
#ifndef DEM_PEER_SURFACE_LEVER_ARM
    const double uix = cix, uiy = ciy, uiz = ciz, ujx = cjx, ujy = cjy, ujz = cjz;
#else
    // Test build only (tests/peer, CROSSCHECK.md): LAMMPS pair granular's sliding velocity, whose
    // spin part uses the full radii; torque arms stay R - g/2 as in LAMMPS. Never defined in the
    // library build.
    const double uix = Ra * nx, uiy = Ra * ny, uiz = Ra * nz, ujx = -Rb * nx, ujy = -Rb * ny, ujz = -Rb * nz;
#endif
    // v_rel = (v_j + w_j x c_j) - (v_i + w_i x c_i)
    ContactKinematics kin;
    kin.v_rel = Vec3(v[b].x() + (wb.y() * ujz - wb.z() * ujy) - (v[a].x() + (wa.y() * uiz - wa.z() * uiy)),
                     v[b].y() + (wb.z() * ujx - wb.x() * ujz) - (v[a].y() + (wa.z() * uix - wa.x() * uiz)),
                     v[b].z() + (wb.x() * ujy - wb.y() * ujx) - (v[a].z() + (wa.x() * uiy - wa.y() * uix)));
    kin.w_rel = Vec3(wb.x() - wa.x(), wb.y() - wa.y(), wb.z() - wa.z());
    const ContactOutput out = contact_law<Options>(p, geo, kin, dt, hist[k]);
    active[k] = 1;
    if (store) {
      pF[k] = out.F;
      pFn[k] = out.Fn;
    }
    // accumulate in list order = partner-id order for both particles
    const double Fx = out.F.x(), Fy = out.F.y(), Fz = out.F.z();
    const double Mx = out.Mr.x(), My = out.Mr.y(), Mz = out.Mr.z();
    f[b] += Vec3(Fx, Fy, Fz);
    t[b] += Vec3((cjy * Fz - cjz * Fy) + Mx, (cjz * Fx - cjx * Fz) + My, (cjx * Fy - cjy * Fx) + Mz);
    f[a] -= Vec3(Fx, Fy, Fz);
    t[a] += Vec3((ciy * -Fz - ciz * -Fy) - Mx, (ciz * -Fx - cix * -Fz) - My, (cix * -Fy - ciy * -Fx) - Mz);
  }
}

}  // namespace

void compute_pair_contacts(ParticleStore& ps, const ContactTable& table, double dt, PairList& pairs,
                           bool store_results) {
  for (std::size_t a = 0; a < ps.size(); ++a) {
    ps.f[a].setZero();
    ps.t[a].setZero();
  }
  // pairs.type is filled in one place, sort_pairs_by_id (the neighbour rebuild)
  if (pairs.type.size() != pairs.size())
    throw std::logic_error("compute_pair_contacts: pair types missing (build the list with sort_pairs_by_id)");
  bool options = false;
  for (const auto& p : table.type) options |= uses_options(p);
  pairs.results_current = false;  // until the loop has written them (a throw leaves them stale)
  if (options) {
    pair_loop<true>(ps, table, dt, pairs, 0, store_results);
  } else {
    // every SIMD level gives the same bits as the scalar loop (tests/unit/test_kernel_simd.cpp)
    const std::size_t done = detail::pair_loop_simd(simd_level(), ps, table, dt, pairs, store_results);
    pair_loop<false>(ps, table, dt, pairs, done, store_results);
  }
  pairs.results_current = store_results;
}

const char* simd_level_name(SimdLevel l) {
  switch (l) {
    case SimdLevel::Avx512vl: return "avx512vl";
    case SimdLevel::Avx2: return "avx2";
    case SimdLevel::Scalar: break;
  }
  return "scalar";
}

SimdLevel simd_cpu_level() {
#ifdef DEM_PEER_SURFACE_LEVER_ARM
  return SimdLevel::Scalar;  // the test-only LAMMPS lever-arm variant exists in the scalar loop only
#else
  static const SimdLevel l = detail::cpu_simd_level();
  return l;
#endif
}

namespace {
/// The cap of DEM_SIMD / DEM_NO_SIMD (read once).
SimdLevel env_simd_cap() {
  if (std::getenv("DEM_NO_SIMD") != nullptr) return SimdLevel::Scalar;
  const char* e = std::getenv("DEM_SIMD");
  if (e == nullptr) return SimdLevel::Avx512vl;
  const std::string v(e);
  if (v == "scalar") return SimdLevel::Scalar;
  if (v == "avx2") return SimdLevel::Avx2;
  return SimdLevel::Avx512vl;
}
}  // namespace

SimdLevel simd_level() {
  static const SimdLevel env = env_simd_cap();
  return std::min({simd_cpu_level(), env, g_simd_cap});
}

void set_simd_level(SimdLevel cap) { g_simd_cap = cap; }

void compute_wall_contacts(ParticleStore& ps, const WallParams& params, const Walls& walls, double dt,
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
    geo.r_area = R;  // particle-wall: rbar = R, L = R (docs/physics.md §2)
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
    ps.f[a] += wl.F[k];
    ps.t[a] += wl.T[k];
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
