#include "dem/sim/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numeric>

#include "dem/core/error.hpp"
#include "dem/integrate/integrator.hpp"

namespace dem {

namespace {
constexpr int kNMax = SyncData::kMaxes + 2;  // + measured, fault flag
Box grid_region(const Box& walls, double reach) {
  Box r = walls;
  const Vec3 m = walls.size() * 0.05 + Vec3::Constant(reach);
  r.lo -= m;
  r.hi += m;
  return r;
}

bool inside(const Box& inner, const Box& outer) {
  return (inner.lo.array() >= outer.lo.array()).all() && (inner.hi.array() <= outer.hi.array()).all();
}
}  // namespace

/// What rank 0 decides for the next step (ONE broadcast per step).
struct Simulation::Broadcast {
  double vel[kNumWalls];
  std::uint8_t rebuild, measure, observe, stop, checkpoint, snapshot, halt, fault;
  std::uint8_t ctrl_error;  ///< the controller threw on rank 0: its message follows (one more bcast)
};

Simulation::Simulation(const Comm& comm, const SimSettings& s) : comm_(comm), s_(s), domain_(comm, s.decomposition) {}

void Simulation::initialize(const std::vector<InitialParticle>& all, const Walls& walls, double growth) {
  walls_ = walls;
  walls_ref_ = walls_.pos;
  growth_ = growth;
  r_max_ = 0;
  for (const auto& p : all) r_max_ = std::max(r_max_, p.radius0);
  const double reach = 2.0 * r_max_ + s_.skin;
  {
    // first partition weighted by the particles per cell (every rank holds the full list): the
    // measured cost (particles + pairs) replaces it at the first load-balance check
    const Box region = grid_region(walls_.box(), reach);
    const CellGrid grid = CellGrid::covering(region, reach);
    std::vector<double> w(static_cast<std::size_t>(grid.ncells()), 0.0);
    for (const auto& p : all) w[static_cast<std::size_t>(grid.cell_of(p.x))] += 1.0;
    domain_.partition(region, reach, w);
  }
  ps_.clear();
  pairs_.clear();
  wall_list_.clear();
  hist_.clear();
  const int me = comm_.rank();
  for (const auto& p : all) {
    if (domain_.owner(p.x) != me) continue;
    ps_.add_owned_raw(p.id, p.mat, p.radius0 * growth, p.radius0, p.mass, p.inertia, p.x, p.v, p.w);
  }
  rebuild_pending_ = true;
  repartition_pending_ = false;
  flags_ = StepFlags{};
}

void Simulation::install_history(std::vector<PairHistoryEntry> pairs, std::vector<WallHistoryEntry> walls) {
  pending_pairs_ = std::move(pairs);
  pending_walls_ = std::move(walls);
  rebuild_pending_ = true;
}

void Simulation::set_growth(double g) {
  growth_ = g;
  for (std::size_t a = 0; a < ps_.size(); ++a) ps_.radius[a] = ps_.radius0[a] * g;
}

void Simulation::zero_velocities() {
  for (std::size_t a = 0; a < ps_.size(); ++a) {
    ps_.v[a].setZero();
    ps_.w[a].setZero();
  }
}

void Simulation::sort_owned_by_id() {
  const std::size_t n = ps_.n_owned();
  if (n < 2) return;
  bool sorted = true;
  for (std::size_t a = 1; a < n && sorted; ++a) sorted = ps_.id[a - 1] < ps_.id[a];
  if (sorted) return;
  std::vector<std::int32_t> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  std::sort(perm.begin(), perm.end(), [&](std::int32_t a, std::int32_t b) { return ps_.id[a] < ps_.id[b]; });
  ps_.permute_owned(perm);
}

void Simulation::rebuild() {
  // 0. no NaN/Inf or escaped particle may enter the cell lists and the migration (issue 9)
  check_health(false);
  // 1. history of every active contact (ids still valid for ghosts), plus any pending restart history
  {
    StageTimers::Scope t(timers_, Stage::Migration);
    hist_.clear();
    std::size_t n_active = pending_pairs_.size();
    for (std::size_t k = 0; k < pairs_.size(); ++k) n_active += pairs_.active[k];
    hist_.reserve(n_active);  // exact: the history is the largest array of the rebuild
    hist_.collect(ps_, pairs_, wall_list_);
    for (const auto& e : pending_pairs_) hist_.insert(e);
    for (const auto& e : pending_walls_) hist_.insert(e);
    std::vector<PairHistoryEntry>().swap(pending_pairs_);  // freed, not only emptied
    std::vector<WallHistoryEntry>().swap(pending_walls_);
    // 2. load balance: measure every check_every rebuilds, repartition past the threshold
    bool repartition = repartition_pending_;
    const double reach = 2.0 * r_max_ + s_.skin;
    std::vector<double> costs;
    if (repartition || (n_rebuilds_ > 0 && n_rebuilds_ % s_.check_every == 0)) {
      costs = domain_.cell_costs(ps_, pairs_);
      if (!inside(walls_.box(), domain_.grid().region())) {
        repartition = true;
      } else if (domain_.current_imbalance(costs) > s_.imbalance_threshold && comm_.size() > 1) {
        repartition = true;
      }
    }
    ps_.clear_ghosts();
    if (repartition) {
      const CellGrid old = domain_.grid();
      const Box region = grid_region(walls_.box(), reach);
      const CellGrid fresh = CellGrid::covering(region, reach);
      if (!(fresh == old)) costs.clear();  // costs were per old cell
      domain_.partition(region, reach, costs);
      repartition_pending_ = false;
    }
    // 3. migration of particles and their contact history
    domain_.migrate(ps_, hist_, repartition);
    sort_owned_by_id();
    for (std::size_t a = 0; a < ps_.n_owned(); ++a) ps_.x_ref[a] = ps_.x[a];
  }
  {
    StageTimers::Scope t(timers_, Stage::Ghosts);
    domain_.build_ghosts(ps_, r_max_ + s_.skin);
  }
  {
    StageTimers::Scope t(timers_, Stage::Neighbor);
    build_pair_list(ps_, s_.skin, pairs_);
    build_wall_list(ps_, walls_, s_.skin, wall_list_);
    sort_pairs_by_id(ps_, pairs_);
    hist_.attach(ps_, pairs_, wall_list_);
    hist_.release();  // between rebuilds the history lives in the lists
  }
  walls_ref_ = walls_.pos;
  rebuild_pending_ = false;
  ++n_rebuilds_;
}

void Simulation::measure(SyncData& d) const {
  d.measured = true;
  const std::size_t nown = ps_.n_owned();
  for (std::size_t a = 0; a < nown; ++a) {
    d.sum_unbalanced.add(ps_.f[a].norm());
    d.kinetic_energy.add(0.5 * ps_.mass[a] * ps_.v[a].squaredNorm() + 0.5 * ps_.inertia[a] * ps_.w[a].squaredNorm());
    d.max_speed = std::max(d.max_speed, ps_.v[a].norm());
  }
  d.n_particles.add(static_cast<double>(nown));
  pairs_.require_results("Simulation::measure");
  for (std::size_t k = 0; k < pairs_.size(); ++k) {
    if (!pairs_.active[k] || static_cast<std::size_t>(pairs_.i[k]) >= nown) continue;  // count once: owner of lo
    const std::int32_t a = pairs_.i[k], b = pairs_.j[k];
    d.sum_contact_force.add(pairs_.F[k].norm());
    d.n_contacts.add(1.0);
    const double g = ps_.radius[a] + ps_.radius[b] - (ps_.x[b] - ps_.x[a]).norm();
    const double frac = g / std::min(ps_.radius[a], ps_.radius[b]);
    const int t = static_cast<int>(pair_type(ps_.mat[a], ps_.mat[b]));
    d.n_by_type[t].add(1.0);
    if (frac > s_.overlap_report_frac) d.n_big_overlap[t].add(1.0);
    d.max_overlap_frac = std::max(d.max_overlap_frac, frac);
  }
  for (std::size_t k = 0; k < wall_list_.size(); ++k) {
    if (!wall_list_.active[k]) continue;
    d.sum_contact_force.add(wall_list_.F[k].norm());
    d.n_contacts.add(1.0);
    const int a = wall_list_.p[k], wk = wall_list_.wall[k];
    const double gap = (wk % 2 == 0 ? 1.0 : -1.0) * (ps_.x[a][wk / 2] - walls_.pos[wk]);
    const double frac = (ps_.radius[a] - gap) / ps_.radius[a];
    const int t = static_cast<int>(ContactType::Wall);
    d.n_by_type[t].add(1.0);
    if (frac > s_.overlap_report_frac) d.n_big_overlap[t].add(1.0);
    d.max_overlap_frac = std::max(d.max_overlap_frac, frac);
  }
}

void Simulation::step(Controller& ctrl) {
  rebuild_or_forward();
  // A NumericalError of a local stage (a NaN reaching a FixedSum, coincident centres) is held
  // and diagnosed collectively (at the health stage or at the end of the step), so that no rank
  // is left waiting.
  local_fault_.clear();
  // health stage (issue 9): every faults.check_every steps and before every measure/observe step
  // (whose sums would throw on a NaN on one rank only)
  const bool health_now =
      (s_.health.check_every > 0 && step_ % s_.health.check_every == 0) || flags_.measure || flags_.observe;
  // the per-pair results are written only when this step reads them (measure, observe, health)
  contacts(s_.store_pair_results || health_now);
  if (health_now) {
    StageTimers::Scope t(timers_, Stage::Stats);
    check_health(true);
  }
  SyncData d;
  try {
    if (flags_.measure) {
      StageTimers::Scope t(timers_, Stage::Stats);
      measure(d);
    }
  } catch (const NumericalError& e) {
    local_fault_ = e.what();
  }
  if (flags_.observe && observer_) observe();
  integrate(d);
  StageTimers::Scope t(timers_, Stage::Comm);
  move_walls(sync_walls(ctrl, d));
}

void Simulation::rebuild_or_forward() {
  if (rebuild_pending_) {
    rebuild();
  } else {
    StageTimers::Scope t(timers_, Stage::Ghosts);
    domain_.forward(ps_);
  }
}

void Simulation::contacts(bool store_results) {
  try {
    {
      StageTimers::Scope t(timers_, Stage::Contacts);
      compute_pair_contacts(ps_, s_.table, s_.dt, pairs_, store_results);
    }
    {
      StageTimers::Scope t(timers_, Stage::Walls);
      wall_sums_.clear();
      compute_wall_contacts(ps_, s_.wall_params, walls_, s_.dt, wall_list_, wall_sums_);
    }
  } catch (const NumericalError& e) {
    local_fault_ = e.what();
  }
}

void Simulation::observe() {
  StageTimers::Scope t(timers_, Stage::Stats);
  // the observer is collective: agree first that no rank holds a fault
  if (comm_.max(local_fault_.empty() ? 0.0 : 1.0) > 0) check_health(false);
  observer_(*this);
}

void Simulation::integrate(SyncData& d) {
  StageTimers::Scope t(timers_, Stage::Integrate);
  damp_and_integrate(ps_, s_.local_damping, s_.dt);
  d.max_disp = max_displacement(ps_);
}

Simulation::Broadcast Simulation::sync_walls(Controller& ctrl, SyncData& d) {
  // ONE reduce to rank 0 (the sums of SyncData::for_each_sum, exact; its maxima), the controller
  // there, ONE broadcast
  d.walls = wall_sums_;
  std::array<FixedSum, SyncData::kSums> sums{};
  double maxes[kNMax];
  {
    int q = 0;
    SyncData::for_each_sum(d, [&](const FixedSum& x) { sums[q++] = x; });
    q = 0;
    SyncData::for_each_max(d, [&](const double& x) { maxes[q++] = x; });
    maxes[q++] = d.measured ? 1.0 : 0.0;
    maxes[q++] = local_fault_.empty() ? 0.0 : 1.0;
  }
  comm_.reduce_sync(sums.data(), SyncData::kSums, maxes, kNMax, 0);
  Broadcast b{};
  std::string err;
  if (comm_.is_master()) {
    SyncData r;
    int q = 0;
    SyncData::for_each_sum(r, [&](FixedSum& x) { x = sums[q++]; });
    q = 0;
    SyncData::for_each_max(r, [&](double& x) { x = maxes[q++]; });
    r.measured = maxes[q++] > 0;
    const bool fault = maxes[q++] > 0;
    last_sync_ = r;
    std::array<double, kNumWalls> vel = walls_.vel;
    StepFlags f;
    try {
      if (!fault) ctrl.control(r, walls_, step_, s_.dt, vel, f);
    } catch (const std::exception& e) {
      err = e.what();
    }
    double wdisp = 0.0;
    for (int k = 0; k < kNumWalls; ++k) {
      b.vel[k] = vel[k];
      wdisp = std::max(wdisp, std::fabs(walls_.pos[k] + vel[k] * s_.dt - walls_ref_[k]));
    }
    b.rebuild = (r.max_disp > 0.5 * s_.skin || wdisp > 0.5 * s_.skin) ? 1 : 0;
    b.measure = f.measure;
    b.observe = f.observe;
    b.stop = f.stop;
    b.checkpoint = f.checkpoint;
    b.snapshot = f.snapshot;
    b.halt = f.halt;
    b.fault = fault ? 1 : 0;
    b.ctrl_error = err.empty() ? 0 : 1;
  }
  // one broadcast per step; the controller's message (rare) only when there is one
  comm_.bcast(&b, sizeof b, 0);
  if (b.ctrl_error) {
    comm_.bcast_string(err);
    throw FaultError("numerical fault at step " + std::to_string(step_) + " (time " + std::to_string(time_) +
                     " s): " + err);
  }
  if (b.fault) check_health(false);  // a rank holds a kernel error: diagnose (throws on every rank)
  return b;
}

void Simulation::move_walls(const Broadcast& b) {
  for (int k = 0; k < kNumWalls; ++k) walls_.vel[k] = b.vel[k];
  walls_.move(s_.dt);
  ++step_;
  time_ += s_.dt;
  flags_.measure = b.measure;
  flags_.observe = b.observe;
  flags_.stop = b.stop;
  flags_.checkpoint = b.checkpoint;
  flags_.snapshot = b.snapshot;
  flags_.halt = b.halt;
  if (b.rebuild) rebuild_pending_ = true;
}

void Simulation::check_health(bool full) {
  HealthReport r;
  scan_particles(ps_, walls_, full, r);
  if (comm_.is_master()) scan_walls(walls_, r);
  if (full) scan_contacts(ps_, pairs_, wall_list_, walls_, s_.health.max_overlap_frac, r);
  if (!local_fault_.empty()) r.rec[static_cast<int>(FaultKind::Kernel)].offer(0, 0, local_fault_);
  // ONE exact all-reduce: every rank takes the same decision
  std::vector<FixedSum> sums = {r.kinetic_energy, r.mass, FixedSum(static_cast<double>(r.faults())),
                                r.elastic_energy};
  sums = comm_.sum(sums);
  const double ke = sums[0].value();
  const std::string ke_msg = kinetic_energy_fault(s_.health, ke, sums[1].value(), ke_ref_);
  if (full) ke_ref_ = std::max(ke, sums[3].value());
  if (sums[2].value() == 0 && ke_msg.empty()) return;
  // a fault: gather the reports to rank 0 for the diagnosis
  const auto all = comm_.gather_bytes(r.to_bytes(), 0);
  std::string msg;
  if (comm_.is_master()) {
    HealthReport m;
    for (const auto& b : all) m.merge(HealthReport::from_bytes(b));
    char head[160];
    std::snprintf(head, sizeof head, "numerical fault at step %ld (time %.6g s, dt %.6g s):", step_, time_, s_.dt);
    msg = head + m.describe();
    if (!ke_msg.empty()) {
      char fast[200];
      std::snprintf(fast, sizeof fast, "; the largest is particle %lld with %.6g J, v = (%.6g, %.6g, %.6g) m/s",
                    static_cast<long long>(m.max_ke_id), m.max_ke, m.max_ke_v.x(), m.max_ke_v.y(), m.max_ke_v.z());
      msg += "\n  " + ke_msg + fast;
    }
  }
  comm_.bcast_string(msg);
  throw FaultError(msg);
}

bool Simulation::run(Controller& ctrl, long max_steps) {
  flags_.stop = false;
  for (long n = 0; n < max_steps; ++n) {
    step(ctrl);
    if (flags_.stop || flags_.halt) return flags_.stop;
  }
  return false;
}

void Simulation::collect_history(std::vector<PairHistoryEntry>& pairs, std::vector<WallHistoryEntry>& walls) const {
  pairs.clear();
  walls.clear();
  for (std::size_t k = 0; k < pairs_.size(); ++k)
    if (pairs_.active[k] && static_cast<std::size_t>(pairs_.i[k]) < ps_.n_owned())
      pairs.push_back({ps_.id[pairs_.i[k]], ps_.id[pairs_.j[k]], pairs_.hist[k]});
  for (std::size_t k = 0; k < wall_list_.size(); ++k)
    if (wall_list_.active[k]) walls.push_back({ps_.id[wall_list_.p[k]], wall_list_.wall[k], wall_list_.hist[k]});
}

double stable_time_step(const Comm& comm, const ParticleStore& ps, const ContactTable& table, double safety) {
  double rmin[2] = {1e300, 1e300}, rmax[2] = {0, 0};
  for (std::size_t a = 0; a < ps.n_owned(); ++a) {
    const int m = static_cast<int>(ps.mat[a]);
    rmin[m] = std::min(rmin[m], ps.radius0[a]);
    rmax[m] = std::max(rmax[m], ps.radius0[a]);
  }
  for (int m = 0; m < 2; ++m) {
    rmin[m] = comm.min(rmin[m]);
    rmax[m] = comm.max(rmax[m]);
  }
  double tmin = 1e300;
  for (std::size_t a = 0; a < ps.n_owned(); ++a) {
    const int m = static_cast<int>(ps.mat[a]), o = 1 - m;
    const double k = max_normal_stiffness(ps.radius0[a], ps.mat[a], table, rmin[o], rmax[o], rmin[m], rmax[m],
                                          rmax[o] > 0);
    // dashpots shorten the critical step (issue 7: beta = 0.6 left the tangential-rotational mode
    // over-corrected every step, a chatter that never met the isotropic unbalanced-force criterion)
    const double R = ps.radius0[a];
    const double zeta = max_damping_ratio(ps.mat[a], table, rmax[o] > 0, 1.0 + ps.mass[a] * R * R / ps.inertia[a]);
    tmin = std::min(tmin, std::sqrt(ps.mass[a] / k) * damped_step_factor(zeta));
  }
  tmin = comm.min(tmin);
  if (!(tmin < 1e299)) throw InputError("time step: no particles");
  return safety * tmin;
}

}  // namespace dem
