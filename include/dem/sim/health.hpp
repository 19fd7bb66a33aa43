#pragma once
/// Numerical fault detectors (issue 9 item 2; docs/reliability.md). Kernels here are plain loops
/// over one rank's data (no MPI, ARCHITECTURE principle 4); Simulation::check_health() runs them
/// as one named stage every `faults.check_every` steps, reduces the reports to rank 0 and raises
/// a FaultError on every rank with the diagnosis.
///
/// Detected:
///  - NaN / Inf in any owned particle's x, v, w, f, t, or in a wall position / velocity;
///  - a particle whose centre is beyond a wall plane (outside the sample box);
///  - an overlap above `faults.max_overlap_frac` of the smaller radius (particle-particle and
///    particle-wall contacts);
///  - a kinetic-energy blow-up: KE > faults.ke_growth x the running reference (the larger of the
///    kinetic and the elastic contact energy at the previous check, at least the floor
///    1/2 M faults.ke_floor_speed^2: elastic energy released into motion is not a blow-up);
///  - (in the stages, with ServoWatch) a servo that does not reach its target within a budget.
///
/// What is reported does not depend on the rank count: for each kind the offender with the
/// smallest (particle id, partner id / wall / field) is named, counts are exact sums, the kinetic
/// energy is summed as a FixedSum.
#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "dem/core/fixed_sum.hpp"
#include "dem/core/types.hpp"
#include "dem/walls/walls.hpp"

namespace dem {

class Config;
class ParticleStore;
struct PairList;
struct WallContactList;

/// Detector settings (config keys faults.*, src/config/schema.cpp).
struct HealthSettings {
  long check_every = 100;        ///< faults.check_every: steps between checks (0 = off)
  double max_overlap_frac = 0;   ///< faults.max_overlap_frac: overlap / smaller radius (0 = off)
  double ke_growth = 100;        ///< faults.ke_growth: KE jump factor between checks (0 = off)
  double ke_floor_speed = 1.0;   ///< faults.ke_floor_speed [m/s]: reference KE >= 1/2 M v^2
};

/// The faults.* keys.
HealthSettings health_settings_from_config(const Config& cfg);

/// Kinds of fault, in the order of the diagnosis.
enum class FaultKind : int { NonFinite = 0, Wall = 1, Outside = 2, Overlap = 3, Kernel = 4 };
inline constexpr int kNumFaultKinds = 5;

/// Name of wall k: "x-", "x+", "y-", "y+", "z-", "z+".
std::string wall_name(int k);

/// The offenders of one kind on one rank (or merged): how many, and the one with the smallest key.
struct FaultRecord {
  long count = 0;
  std::int64_t key0 = std::numeric_limits<std::int64_t>::max();
  std::int64_t key1 = std::numeric_limits<std::int64_t>::max();
  std::string text;  ///< description of the offender with the smallest key
  void offer(std::int64_t k0, std::int64_t k1, const std::string& what);
  void merge(const FaultRecord& o);
};

/// One rank's (or the merged) health report.
struct HealthReport {
  std::array<FaultRecord, kNumFaultKinds> rec;
  FixedSum kinetic_energy;  ///< over finite owned particles [J] (terms capped at 1e15 J)
  FixedSum mass;            ///< over owned particles [kg]
  FixedSum elastic_energy;  ///< 1/2 |Fn| g over the active contacts, each once [J]
  double max_ke = -1;       ///< largest single-particle KE [J] and its particle (ties: smaller id)
  std::int64_t max_ke_id = -1;
  Vec3 max_ke_v = Vec3::Zero();

  long faults() const;
  void merge(const HealthReport& o);
  std::vector<char> to_bytes() const;
  static HealthReport from_bytes(const std::vector<char>& b);
  /// The diagnosis, one line per kind found (empty when none).
  std::string describe() const;
};

/// Owned particles: finite state (x, v, w and, when with_forces, f and t), centre inside the six
/// wall planes, kinetic energy and mass sums, the particle with the largest KE.
void scan_particles(const ParticleStore& ps, const Walls& walls, bool with_forces, HealthReport& r);
/// The six walls: finite positions and velocities, lower wall below the upper one. Walls are
/// replicated: call on one rank only (rank 0) so the count is not multiplied.
void scan_walls(const Walls& walls, HealthReport& r);
/// Contacts: the listed pairs whose lower-id particle is owned (each pair once over all ranks) and
/// the owned particles' wall contacts. Overlaps above max_frac of the smaller radius (max_frac <= 0:
/// off) and the elastic energy 1/2 |Fn| g of the active ones (Fn of the last contact-kernel call).
/// Needs the ghost positions current (after the forward copy) and the kernels of the step done.
void scan_contacts(const ParticleStore& ps, const PairList& pairs, const WallContactList& wl, const Walls& walls,
                   double max_frac, HealthReport& r);

/// Kinetic-energy blow-up rule (the same on every rank, from exact sums). Returns the diagnosis
/// line or "" when fine. `reference`: the larger of the kinetic and the elastic energy at the
/// previous check (< 0: none yet).
std::string kinetic_energy_fault(const HealthSettings& s, double ke, double mass, double reference);

/// A servo that must reach its target within a step budget (faults.servo_tol,
/// faults.servo_max_steps). Rank 0, pure: fed with the measured and target stress of an axis on
/// every step; throws NumericalError naming the walls, the target, the measured value and the
/// budget once the relative error has stayed above tol for more than max_steps steps.
class ServoWatch {
 public:
  ServoWatch() = default;
  ServoWatch(double tol, long max_steps) : tol_(tol), max_steps_(max_steps) {}
  void update(long step, int axis, double target, double measured);
  /// Steps the axis has been out of tolerance (state for checkpoints).
  long out_since(int axis) const { return since_[axis]; }
  void set_out_since(int axis, long s) { since_[axis] = s; }

 private:
  double tol_ = 0;
  long max_steps_ = 0;
  std::array<long, 3> since_{-1, -1, -1};  ///< first step of the current out-of-tolerance run (-1: in tolerance)
};

}  // namespace dem
