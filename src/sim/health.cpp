#include "dem/sim/health.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "dem/config/config.hpp"
#include "dem/core/bytes.hpp"
#include "dem/core/error.hpp"
#include "dem/neighbor/pair_list.hpp"
#include "dem/particles/particle_store.hpp"

namespace dem {

namespace {

std::string g(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", x);
  return b;
}
std::string vec(const Vec3& v) { return "(" + g(v.x()) + ", " + g(v.y()) + ", " + g(v.z()) + ")"; }
bool finite(const Vec3& v) { return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()); }

const char* kind_title(int k) {
  switch (static_cast<FaultKind>(k)) {
    case FaultKind::NonFinite: return "particle(s) with a non-finite (NaN/Inf) state";
    case FaultKind::Wall: return "wall(s) with a bad state";
    case FaultKind::Outside: return "particle(s) outside the walls";
    case FaultKind::Overlap: return "contact(s) overlapping more than faults.max_overlap_frac";
    default: return "error(s) raised by a kernel";
  }
}

void put_string(ByteWriter& w, const std::string& s) {
  w.put(static_cast<std::uint64_t>(s.size()));
  for (char c : s) w.put(c);
}
std::string get_string(ByteReader& r) {
  const auto n = r.get<std::uint64_t>();
  std::string s;
  s.reserve(n);
  for (std::uint64_t k = 0; k < n; ++k) s.push_back(r.get<char>());
  return s;
}

}  // namespace

HealthSettings health_settings_from_config(const Config& cfg) {
  HealthSettings h;
  h.check_every = cfg.get_int("faults.check_every");
  h.max_overlap_frac = cfg.get_real("faults.max_overlap_frac");
  h.ke_growth = cfg.get_real("faults.ke_growth");
  h.ke_floor_speed = cfg.get_real("faults.ke_floor_speed");
  return h;
}

std::string wall_name(int k) {
  static const char* n[kNumWalls] = {"x-", "x+", "y-", "y+", "z-", "z+"};
  return k >= 0 && k < kNumWalls ? n[k] : "?";
}

void FaultRecord::offer(std::int64_t k0, std::int64_t k1, const std::string& what) {
  ++count;
  if (k0 < key0 || (k0 == key0 && k1 < key1)) {
    key0 = k0;
    key1 = k1;
    text = what;
  }
}

void FaultRecord::merge(const FaultRecord& o) {
  count += o.count;
  if (o.count > 0 && (o.key0 < key0 || (o.key0 == key0 && o.key1 < key1) ||
                      (o.key0 == key0 && o.key1 == key1 && o.text < text))) {
    key0 = o.key0;
    key1 = o.key1;
    text = o.text;
  }
}

long HealthReport::faults() const {
  long n = 0;
  for (const auto& r : rec) n += r.count;
  return n;
}

void HealthReport::merge(const HealthReport& o) {
  for (int k = 0; k < kNumFaultKinds; ++k) rec[k].merge(o.rec[k]);
  kinetic_energy += o.kinetic_energy;
  mass += o.mass;
  elastic_energy += o.elastic_energy;
  if (o.max_ke > max_ke || (o.max_ke == max_ke && o.max_ke_id < max_ke_id)) {
    max_ke = o.max_ke;
    max_ke_id = o.max_ke_id;
    max_ke_v = o.max_ke_v;
  }
}

std::vector<char> HealthReport::to_bytes() const {
  std::vector<char> b;
  ByteWriter w(b);
  for (const auto& r : rec) {
    w.put(r.count);
    w.put(r.key0);
    w.put(r.key1);
    put_string(w, r.text);
  }
  w.put(kinetic_energy.raw());
  w.put(mass.raw());
  w.put(elastic_energy.raw());
  w.put(max_ke);
  w.put(max_ke_id);
  w.put(max_ke_v);
  return b;
}

HealthReport HealthReport::from_bytes(const std::vector<char>& b) {
  HealthReport h;
  ByteReader r(b);
  for (auto& x : h.rec) {
    x.count = r.get<long>();
    x.key0 = r.get<std::int64_t>();
    x.key1 = r.get<std::int64_t>();
    x.text = get_string(r);
  }
  h.kinetic_energy = FixedSum::from_raw(r.get<Int128>());
  h.mass = FixedSum::from_raw(r.get<Int128>());
  h.elastic_energy = FixedSum::from_raw(r.get<Int128>());
  h.max_ke = r.get<double>();
  h.max_ke_id = r.get<std::int64_t>();
  h.max_ke_v = r.get<Vec3>();
  return h;
}

std::string HealthReport::describe() const {
  std::string s;
  for (int k = 0; k < kNumFaultKinds; ++k) {
    if (rec[k].count == 0) continue;
    s += "\n  " + std::to_string(rec[k].count) + " " + kind_title(k) + "; first: " + rec[k].text;
  }
  return s;
}

void scan_particles(const ParticleStore& ps, const Walls& walls, bool with_forces, HealthReport& r) {
  const std::size_t n = ps.n_owned();
  auto& nf = r.rec[static_cast<int>(FaultKind::NonFinite)];
  auto& out = r.rec[static_cast<int>(FaultKind::Outside)];
  for (std::size_t a = 0; a < n; ++a) {
    const Vec3* fields[5] = {&ps.x[a], &ps.v[a], &ps.w[a], &ps.f[a], &ps.t[a]};
    static const char* names[5] = {"position x", "velocity v", "angular velocity w", "force f", "torque t"};
    static const char* units[5] = {"m", "m/s", "rad/s", "N", "N m"};
    bool ok = true;
    for (int q = 0; q < (with_forces ? 5 : 3); ++q) {
      if (!finite(*fields[q])) {
        nf.offer(ps.id[a], q,
                 "particle " + std::to_string(ps.id[a]) + " has a non-finite " + names[q] + " = " + vec(*fields[q]) +
                     " " + units[q] + " (x = " + vec(ps.x[a]) + " m, v = " + vec(ps.v[a]) + " m/s, radius " +
                     g(ps.radius[a]) + " m)");
        ok = false;
        break;
      }
    }
    if (!std::isfinite(ps.mass[a]) || !(ps.mass[a] > 0) || !std::isfinite(ps.radius[a])) {
      nf.offer(ps.id[a], 9,
               "particle " + std::to_string(ps.id[a]) + " has mass " + g(ps.mass[a]) + " kg, radius " +
                   g(ps.radius[a]) + " m");
      ok = false;
    }
    if (!ok) continue;
    for (int k = 0; k < kNumWalls; ++k) {
      const int axis = k / 2;
      const double beyond = (k % 2 == 0) ? walls.pos[k] - ps.x[a][axis] : ps.x[a][axis] - walls.pos[k];
      if (beyond > 0) {
        out.offer(ps.id[a], k,
                  "particle " + std::to_string(ps.id[a]) + " at x = " + vec(ps.x[a]) + " m (radius " +
                      g(ps.radius[a]) + " m) is beyond wall " + wall_name(k) + " (at " + g(walls.pos[k]) + " m) by " +
                      g(beyond) + " m");
      }
    }
    const double e = 0.5 * ps.mass[a] * ps.v[a].squaredNorm() + 0.5 * ps.inertia[a] * ps.w[a].squaredNorm();
    if (std::isfinite(e)) {
      r.kinetic_energy.add(std::min(e, 1e15));
      if (e > r.max_ke || (e == r.max_ke && ps.id[a] < r.max_ke_id)) {
        r.max_ke = e;
        r.max_ke_id = ps.id[a];
        r.max_ke_v = ps.v[a];
      }
    }
    if (std::isfinite(ps.mass[a])) r.mass.add(std::min(ps.mass[a], 1e15));
  }
}

void scan_walls(const Walls& walls, HealthReport& r) {
  auto& rec = r.rec[static_cast<int>(FaultKind::Wall)];
  for (int k = 0; k < kNumWalls; ++k) {
    if (!std::isfinite(walls.pos[k]) || !std::isfinite(walls.vel[k]))
      rec.offer(k, 0, "wall " + wall_name(k) + " has position " + g(walls.pos[k]) + " m, velocity " + g(walls.vel[k]) +
                          " m/s");
  }
  for (int a = 0; a < 3; ++a) {
    if (!(walls.pos[2 * a + 1] > walls.pos[2 * a]))
      rec.offer(2 * a + 1, 1, "wall " + wall_name(2 * a + 1) + " (at " + g(walls.pos[2 * a + 1]) +
                                  " m) is not above wall " + wall_name(2 * a) + " (at " + g(walls.pos[2 * a]) +
                                  " m): the walls crossed");
  }
}

void scan_contacts(const ParticleStore& ps, const PairList& pairs, const WallContactList& wl, const Walls& walls,
                   double max_frac, HealthReport& r) {
  const bool overlaps = max_frac > 0;
  auto& rec = r.rec[static_cast<int>(FaultKind::Overlap)];
  const std::size_t nown = ps.n_owned();
  auto energy = [&](double Fn, double g) {
    const double e = 0.5 * std::fabs(Fn) * g;
    if (std::isfinite(e) && e > 0) r.elastic_energy.add(std::min(e, 1e15));
  };
  const bool have_fn =
      pairs.results_current && pairs.Fn.size() == pairs.size() && pairs.active.size() == pairs.size();
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const std::int32_t a = pairs.i[k], b = pairs.j[k];
    if (static_cast<std::size_t>(a) >= nown) continue;  // each pair once: the owner of its lower id
    const double Rmin = std::min(ps.radius[a], ps.radius[b]);
    const double gap = ps.radius[a] + ps.radius[b] - (ps.x[b] - ps.x[a]).norm();
    if (have_fn && pairs.active[k]) energy(pairs.Fn[k], gap);
    if (!overlaps) continue;
    const double frac = gap / Rmin;
    if (frac > max_frac) {
      const std::int64_t lo = std::min(ps.id[a], ps.id[b]), hi = std::max(ps.id[a], ps.id[b]);
      rec.offer(lo, hi,
                "contact " + std::to_string(lo) + "-" + std::to_string(hi) + " (" +
                    std::string(to_string(pair_type(ps.mat[a], ps.mat[b]))) + ") overlaps by " + g(gap) + " m = " +
                    g(frac) + " of the smaller radius " + g(Rmin) + " m (limit faults.max_overlap_frac = " +
                    g(max_frac) + ")");
    }
  }
  const bool have_wfn = wl.Fn.size() == wl.size() && wl.active.size() == wl.size();
  for (std::size_t k = 0; k < wl.size(); ++k) {
    const int a = wl.p[k], wk = wl.wall[k];
    const double gap = (wk % 2 == 0 ? 1.0 : -1.0) * (ps.x[a][wk / 2] - walls.pos[wk]);
    if (have_wfn && wl.active[k]) energy(wl.Fn[k], ps.radius[a] - gap);
    if (!overlaps) continue;
    const double frac = (ps.radius[a] - gap) / ps.radius[a];
    if (frac > max_frac) {
      rec.offer(ps.id[a], -1 - wk,
                "contact " + std::to_string(ps.id[a]) + "-wall " + wall_name(wk) + " overlaps by " +
                    g(ps.radius[a] - gap) + " m = " + g(frac) + " of the radius " + g(ps.radius[a]) +
                    " m (limit faults.max_overlap_frac = " + g(max_frac) + ")");
    }
  }
}

std::string kinetic_energy_fault(const HealthSettings& s, double ke, double mass, double reference) {
  if (!(s.ke_growth > 0)) return "";
  const double floor = 0.5 * mass * s.ke_floor_speed * s.ke_floor_speed;
  const double ref = std::max(reference, floor);
  if (!(ke > s.ke_growth * ref)) return "";
  return "kinetic energy " + g(ke) + " J is " + g(ke / ref) + " x its running reference " + g(ref) +
         " J (the larger of the kinetic and the elastic energy at the previous check, " + g(std::max(reference, 0.0)) +
         " J, at least 1/2 M v^2 = " + g(floor) + " J with faults.ke_floor_speed = " + g(s.ke_floor_speed) +
         " m/s), above faults.ke_growth = " + g(s.ke_growth);
}

void ServoWatch::update(long step, int axis, double target, double measured) {
  if (max_steps_ <= 0 || !(tol_ > 0)) return;
  const double err = target != 0 ? measured / target - 1.0 : 0.0;
  if (!(std::fabs(err) <= tol_)) {  // NaN counts as out of tolerance
    if (since_[axis] < 0) since_[axis] = step;
    if (step - since_[axis] >= max_steps_) {
      static const char* what[3] = {"x walls (sigma1)", "y walls (sigma2)", "z walls (sigma3)"};
      throw NumericalError("servo of the " + std::string(what[axis]) + " did not reach its target " +
                           g(target / 1e3) + " kPa within faults.servo_max_steps = " + std::to_string(max_steps_) +
                           " steps: measured " + g(measured / 1e3) + " kPa (error " + g(100 * err) +
                           " %, tolerance faults.servo_tol = " + g(100 * tol_) + " %) since step " +
                           std::to_string(since_[axis]) + "; raise servo.v_max or lower the strain rate "
                           "(shear.inertial_number)");
    }
  } else {
    since_[axis] = -1;
  }
}

}  // namespace dem
