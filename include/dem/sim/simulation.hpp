#pragma once
/// The Simulation owns the parts and advances them. step() reads as the list of named stages of
/// one time step (ARCHITECTURE principle 2), each a private member:
///
///   rebuild_or_forward → contacts (pairs, then walls) → [check_health] → [measure] → [observe]
///   → integrate → sync_walls (ONE reduce → rank-0 controller → ONE broadcast) → move_walls
///
/// What a test stage does (servo, constant-rate platens, stop criteria, output schedule) lives in
/// a Controller that runs on rank 0 only and sees the reduced, partition-independent sums.
#include <array>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "dem/contact/contact_kernel.hpp"
#include "dem/contact/history_map.hpp"
#include "dem/core/timers.hpp"
#include "dem/neighbor/pair_list.hpp"
#include "dem/parallel/domain.hpp"
#include "dem/particles/particle_store.hpp"
#include "dem/sim/health.hpp"
#include "dem/walls/walls.hpp"

namespace dem {

/// Contact-overlap classes counted for the docs/physics.md §2.7 check on Table 2.
inline constexpr int kOverlapClasses = kNumContactTypes;

/// What rank 0 receives every step (exact sums; the same on any rank count).
struct SyncData {
  WallSums walls;
  double max_disp = 0;  ///< largest particle displacement since the last rebuild [m]
  // filled on measure steps only
  bool measured = false;
  FixedSum sum_unbalanced;  ///< sum over particles of |net contact force| [N]
  FixedSum n_particles;
  FixedSum sum_contact_force;  ///< sum over contacts (pp once + wall) of |F| [N]
  FixedSum n_contacts;
  FixedSum kinetic_energy;  ///< [J]
  std::array<FixedSum, kOverlapClasses> n_big_overlap{};  ///< overlaps > faults.overlap_report_frac per type
  std::array<FixedSum, kOverlapClasses> n_by_type{};      ///< contacts per type
  double max_overlap_frac = 0;  ///< largest overlap / smaller radius
  double max_speed = 0;         ///< largest particle speed [m/s]

  /// Every exact sum, in the one fixed order of the step's reduction (packing and unpacking
  /// both walk this list, so they cannot disagree).
  template <class S, class F>
  static void for_each_sum(S& d, F&& f) {
    for (int w = 0; w < kNumWalls; ++w) {
      for (int c = 0; c < 3; ++c) f(d.walls.force[w][c]);
      f(d.walls.kn[w]);
      f(d.walls.contacts[w]);
    }
    for (auto* x : {&d.sum_unbalanced, &d.n_particles, &d.sum_contact_force, &d.n_contacts, &d.kinetic_energy}) f(*x);
    for (auto& x : d.n_big_overlap) f(x);
    for (auto& x : d.n_by_type) f(x);
  }
  /// Every value reduced by max, in the same sense.
  template <class S, class F>
  static void for_each_max(S& d, F&& f) {
    for (auto* x : {&d.max_disp, &d.max_overlap_frac, &d.max_speed}) f(*x);
  }
  static constexpr int kSums = kNumWalls * 5 + 5 + 2 * kOverlapClasses;
  static constexpr int kMaxes = 3;

  double unbalanced_ratio() const {
    const double nc = n_contacts.value(), np = n_particles.value();
    if (nc <= 0 || np <= 0) return 0.0;
    const double fc = sum_contact_force.value() / nc;
    return fc > 0 ? (sum_unbalanced.value() / np) / fc : 0.0;
  }
};

/// What rank 0 decides for the next step (broadcast).
struct StepFlags {
  bool measure = false;     ///< fill the measured part of SyncData next step
  bool observe = false;     ///< run the observer (statistics, time series) next step
  bool stop = false;        ///< the stage is finished
  bool checkpoint = false;  ///< write a checkpoint after this step
  bool snapshot = false;    ///< with observe: also write a particle/contact snapshot
  bool halt = false;        ///< checkpoint and end the run after this step (signal, step limit)
};

/// Decides wall velocities and flags from the reduced data. Runs on rank 0 only.
class Controller {
 public:
  virtual ~Controller() = default;
  virtual void control(const SyncData& d, const Walls& walls, long step, double dt,
                       std::array<double, kNumWalls>& vel, StepFlags& flags) = 0;
};

class Simulation;
/// Called on every rank on observe steps, after the contact forces of the step are known and
/// before integration (statistics, snapshots). Collective.
using Observer = std::function<void(Simulation&)>;

struct SimSettings {
  double dt = 1e-7;
  double skin = 1e-4;            ///< Verlet skin [m]
  double local_damping = 0.7;    ///< PFC alpha
  ContactTable table;
  WallParams wall_params{};
  std::string decomposition = "cartesian";
  double imbalance_threshold = 1.1;
  int check_every = 20;          ///< rebuilds between imbalance checks
  double overlap_report_frac = 0.2;
  HealthSettings health;         ///< numerical fault detectors (faults.*, issue 9)
  /// Store the per-pair results (PairList::F, Fn) at every step. Off: only on the steps that read
  /// them (measure, observe, the full health check), 32 bytes less memory traffic per pair on the
  /// others (issue 8). Tools that read sim.pairs() after an arbitrary step set it.
  bool store_pair_results = false;
};

class Simulation {
 public:
  Simulation(const Comm& comm, const SimSettings& s);

  /// Start from particles given identically on every rank (each keeps what it owns). Masses and
  /// inertias as given; radius = radius0 x growth.
  struct InitialParticle {
    ParticleId id;
    Material mat;
    double radius0, mass, inertia;
    Vec3 x, v, w;
  };
  void initialize(const std::vector<InitialParticle>& all, const Walls& walls, double growth = 1.0);
  /// Contact histories to install at the next rebuild (restart). Entries not involving an owned
  /// particle are ignored.
  void install_history(std::vector<PairHistoryEntry> pairs, std::vector<WallHistoryEntry> walls);

  /// One time step.
  void step(Controller& ctrl);
  /// Run until the controller says stop (or max_steps; returns false then).
  bool run(Controller& ctrl, long max_steps);

  /// The health stage (issue 9, dem/sim/health.hpp). Collective. `full`: also the overlaps (needs
  /// the ghost positions current and the contact forces of the step) and the update of the
  /// kinetic-energy reference; otherwise the owned particles and the walls only (before a rebuild,
  /// before a checkpoint). On a fault, throws FaultError on every rank with the diagnosis.
  void check_health(bool full);
  /// Kinetic-energy reference of the blow-up detector (checkpointed, so a restart detects alike).
  double ke_reference() const { return ke_ref_; }
  void set_ke_reference(double e) { ke_ref_ = e; }

  /// Force a neighbour rebuild (and a repartition) before the next step.
  void request_rebuild(bool repartition = false) { rebuild_pending_ = true; repartition_pending_ |= repartition; }
  /// Set the radius growth factor of every particle (rearrangement stage).
  void set_growth(double g);
  double growth() const { return growth_; }
  /// Replace the contact parameters (stage friction values); takes effect next step.
  void set_contact_table(const ContactTable& t) { s_.table = t; }
  void set_wall_params(const WallParams& p) { s_.wall_params = p; }
  void set_observer(Observer o) { observer_ = std::move(o); }
  void zero_velocities();

  // ---- state (read by stats, I/O, tests)
  const Comm& comm() const { return comm_; }
  const ParticleStore& particles() const { return ps_; }
  ParticleStore& particles_mut() { return ps_; }
  const PairList& pairs() const { return pairs_; }
  const WallContactList& wall_contacts() const { return wall_list_; }
  const Walls& walls() const { return walls_; }
  Walls& walls_mut() { return walls_; }
  const SyncData& last_sync() const { return last_sync_; }  ///< valid on rank 0
  const WallSums& local_wall_sums() const { return wall_sums_; }
  const SimSettings& settings() const { return s_; }
  double dt() const { return s_.dt; }
  void set_dt(double dt) { s_.dt = dt; }
  long step_count() const { return step_; }
  double time() const { return time_; }
  void set_clock(long step, double time) { step_ = step; time_ = time; }
  /// Flags decided at the end of the last step for the next one (checkpoint/restart).
  const StepFlags& flags() const { return flags_; }
  void set_flags(const StepFlags& f) { flags_ = f; }
  const Domain& domain() const { return domain_; }
  StageTimers& timers() { return timers_; }
  long rebuilds() const { return n_rebuilds_; }
  double r_max() const { return r_max_; }
  /// Every active contact history involving an owned particle (checkpoint), pairs once (owner of lo).
  void collect_history(std::vector<PairHistoryEntry>& pairs, std::vector<WallHistoryEntry>& walls) const;

 private:
  struct Broadcast;  ///< rank 0's decision for the next step (simulation.cpp)
  // the stages of step(), in order
  void rebuild_or_forward();
  void contacts(bool store_results);
  void measure(SyncData& d) const;
  void observe();
  void integrate(SyncData& d);
  Broadcast sync_walls(Controller& ctrl, SyncData& d);
  void move_walls(const Broadcast& b);
  void rebuild();
  /// Owned particles in id order: ids follow a space-filling curve (generation), so this is also
  /// a spatial order for the caches.
  void sort_owned_by_id();

  Comm comm_;
  SimSettings s_;
  Domain domain_;
  ParticleStore ps_;
  PairList pairs_;
  WallContactList wall_list_;
  HistoryMap hist_;
  Walls walls_;
  std::array<double, kNumWalls> walls_ref_{};  ///< wall positions at the last rebuild
  WallSums wall_sums_;
  SyncData last_sync_;
  StepFlags flags_;
  Observer observer_;
  StageTimers timers_;
  double r_max_ = 0;
  double growth_ = 1.0;
  long step_ = 0;
  double time_ = 0;
  long n_rebuilds_ = 0;
  bool rebuild_pending_ = true;
  bool repartition_pending_ = true;
  bool growth_changed_ = false;
  double ke_ref_ = -1;       ///< kinetic energy at the last full health check (< 0: none yet)
  std::string local_fault_;  ///< a NumericalError a kernel raised on this rank this step
  std::vector<PairHistoryEntry> pending_pairs_;
  std::vector<WallHistoryEntry> pending_walls_;
};

/// Time step rule of docs/physics.md §3 over the given particles: dt = s min_i sqrt(m_i / k_i) f(zeta_i)
/// (collective), f = damped_step_factor of the largest contact damping ratio the particle can see
/// (max_damping_ratio; f = 1 without dashpots, so undamped runs keep the docs/physics.md §3 step bit for bit).
double stable_time_step(const Comm& comm, const ParticleStore& ps, const ContactTable& table, double safety);

}  // namespace dem
