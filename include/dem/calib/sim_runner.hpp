#pragma once
/// Running many DEM simulations for the closed loop (issue 7): MPI_COMM_WORLD is split into groups
/// (Comm::split), each group runs one TriaxialTest at a time, and every result is cached on disk by
/// a hash of everything that decides it, so an interrupted or repeated calibration costs nothing
/// for the simulations it has already done.
///
/// Protocol of one simulation (stated in every report):
///   1. The rearranged sample (generation + frictionless rearrangement, docs/physics.md §5.1-5.2) depends only
///      on sample.*, rearrange.*, integration.*, neighbor.* and the seed; it is run ONCE with Table 2
///      stiffness and cached as a checkpoint (RunOptions::checkpoint_at_stop).
///   2. Every trial parameter set continues that state (RunOptions::restart_new_parameters: its own
///      contact table, effects and docs/physics.md §3 time step) through isotropic compression (preparation
///      friction from the density mapping) and then
///        shear: constant-b shearing to shear.eps1_end_pct; result eps1 [%], q/sigma3, eps_v [%];
///        iso:   isotropic loading with the Table 2 (shearing) friction through the mean stresses
///               p_levels_kPa, each level held by the six-wall servo to isotropic.stress_tol and
///               isotropic.unbalanced_tol; result p [kPa], void ratio, eps_v [%] from the first level.
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "dem/config/config.hpp"
#include "dem/parallel/comm.hpp"

namespace dem::calib {

/// Bump when a change of the code changes simulation results (invalidates every cached result).
inline constexpr int kCacheEpoch = 1;

enum class SimKind { Shear, Iso };

struct SimRequest {
  Config cfg;                       ///< the full solver config of this simulation (output.dir is set by the runner)
  SimKind kind = SimKind::Shear;
  std::vector<double> p_levels_kPa; ///< iso: load steps after preparation (empty: preparation only)
  std::string label;                ///< for the log
};

/// A halt signal (SIGTERM, SIGINT, SIGUSR1: a batch system's time limit, Ctrl-C) stopped the
/// simulations. Thrown by SimRunner::run on every rank together; the cache holds every simulation
/// that finished (an interrupted one is not cached), so the same command continues from there.
class Interrupted : public Error {
 public:
  using Error::Error;
};

struct SimResult {
  bool ok = false;
  bool interrupted = false; ///< halted by a signal (never cached)
  bool storage_full = false; ///< a write the storage refused (StorageError; never cached)
  std::string error;
  SimKind kind = SimKind::Shear;
  std::vector<double> x;   ///< shear: eps1 [%]; iso: p [kPa]
  std::vector<double> y1;  ///< shear: q / sigma3; iso: void ratio
  std::vector<double> y2;  ///< shear: eps_v [%] (compression +); iso: eps_v [%] from the first point
  double e_iso = 0;        ///< void ratio at the end of the isotropic compression (preparation)
  double p_iso_kPa = 0;    ///< mean stress then
  double inertial_number = 0;  ///< mean during shearing
  long n_particles = 0;
  long steps = 0;
  double seconds = 0;
  std::string key;         ///< cache key
  bool cached = false;     ///< read from the cache rather than run in this batch
};

/// Hash (FNV-1a 64, hex) of a string.
std::string hash_hex(const std::string& s);
/// Cache key of a request: epoch, kind, levels and the config with the keys that cannot change the
/// result (output.dir/csv/progress, checkpoint.*, stats.*) normalised.
std::string request_key(const SimRequest& r);
/// The config of the cached rearranged sample behind a request (only the keys that decide it kept).
Config rearrangement_config(const Config& cfg);

class SimRunner {
 public:
  /// Collective over `world`. ranks_per_sim ranks per group (the last group takes any remainder).
  SimRunner(const Comm& world, int ranks_per_sim, std::string cache_dir, bool verbose = true);
  /// Run (or read from the cache) every request. Collective; every rank gets every result. After a
  /// halt signal no group starts another simulation, the running ones checkpoint-halt and are
  /// dropped, and every rank throws Interrupted.
  std::vector<SimResult> run(const std::vector<SimRequest>& reqs);

  const Comm& world() const { return world_; }
  int n_groups() const { return n_groups_; }
  long n_run() const { return n_run_; }
  long n_cached() const { return n_cached_; }
  double sim_seconds() const { return sim_seconds_; }  ///< summed wall time of the simulations run
  const std::string& cache_dir() const { return cache_; }

 private:
  std::string rearranged_sample(const Config& cfg);  // group-collective; path of the cached checkpoint
  SimResult run_one(const SimRequest& r, const std::string& key);  // group-collective
  Comm world_, group_;
  int n_groups_ = 1, color_ = 0;
  std::string cache_;
  bool verbose_;
  /// Whether this group must stop: a signal recorded on the group master (bcast: one decision per group).
  bool group_stop();
  std::set<std::string> checked_samples_;  ///< rearranged samples read whole by this process (group master)
  long n_run_ = 0, n_cached_ = 0;
  double sim_seconds_ = 0;
};

/// Format of a cached result file. 2: a '# format = 2' line and a last line '# end = <rows>'.
inline constexpr long kResultFormat = 2;
/// Write one result file (text: '# key = value' lines, then x,y1,y2 rows, then '# end = <rows>'),
/// atomically: <path>.tmp, fsync, rename.
void write_result_file(const std::string& path, const SimResult& r);
/// Read one result file; nullopt (and why) when it is not a whole entry: unreadable, a header
/// without ok/kind, a cut or malformed row, no end line (format 2) or a row count other than its
/// end line's. Entries of format 1 (no format line, no end line) are read as before.
std::optional<SimResult> read_cached_result(const std::string& path, std::string* why = nullptr);
/// read_cached_result that throws InputError naming the file and why.
SimResult read_result_file(const std::string& path);

}  // namespace dem::calib
