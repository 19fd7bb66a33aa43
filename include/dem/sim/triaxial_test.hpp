#pragma once
/// The true triaxial test end to end (docs/physics.md §5, issue 4): generation, rearrangement, isotropic
/// servo compression, constant-sigma3 / constant-b shearing; time series (HDF5 + CSV), snapshots
/// with XDMF, checkpoints and restart at any rank count, progress on rank 0.
///
/// Output folder:
///   results.h5         config + code version (attributes), /timeseries/<column>, /snapshots/<label>
///                      (external links), attribute status = running | complete | halted ... |
///                      failed: <why>; written last (timeseries.csv before it), so a status
///                      'complete' means every file of the run is whole
///   timeseries.csv     the same time series
///   snapshots/*.h5     particles and contacts at chosen strains; snapshots.xdmf opens them in ParaView
///   checkpoints/ckpt_<step>.h5
///   sample.h5          (stop_after with checkpoint_at_stop) the state at the stop: with stop_after =
///                      isotropic a prepared sample that shearing runs start from (from_sample)
#include <memory>
#include <string>
#include <vector>

#include "dem/config/config.hpp"
#include "dem/io/checkpoint.hpp"
#include "dem/io/snapshot.hpp"
#include "dem/io/timeseries.hpp"
#include "dem/sim/simulation.hpp"
#include "dem/sim/stages.hpp"

namespace dem {

struct RunOptions {
  std::string restart;          ///< checkpoint file, or "auto" = the newest in <output>/checkpoints
  bool overwrite = false;       ///< allow an output folder that already holds results
  bool quiet = false;           ///< no progress line
  std::string stop_after;       ///< "", "rearrange" or "isotropic": end the run after that stage
  long halt_after_steps = -1;   ///< checkpoint and stop when the step count (from the start of the test, not of
                                ///< this run: it carries over restarts) reaches this (tests)
  /// Test hook (issue 9, tests/regression/faults.py): damage the state before step inject_step.
  /// nan_velocity: v of particle N/2 = (NaN, 0, 0); kick: v of particle N/2 = (1000, 0, 0) m/s;
  /// wall_through: wall x+ jumps to the middle of the box; nan_wall: wall z+ position = NaN.
  std::string inject_fault;
  long inject_step = -1;
  /// With stop_after: write a checkpoint of the state at the stop, marked as a finished stage
  /// (last_checkpoint() names it), and copy it to <output.dir>/sample.h5. The status is then
  /// "stopped after <stage> ...", never "complete". The calibration caches the rearranged sample
  /// this way (issue 7); dem_triaxial --stop-after always sets it.
  bool checkpoint_at_stop = false;
  /// With restart: continue the checkpoint's STATE (particles, contacts, walls, stage) under the
  /// PARAMETERS of the given Config (contact table, effects, stage settings) and the docs/physics.md §3 time
  /// step recomputed from them (or integration.dt_fixed). The calibration starts every trial
  /// parameter set from one cached rearranged sample this way (issue 7).
  bool restart_new_parameters = false;
  /// A prepared sample (a checkpoint written at the end of the isotropic stage, e.g.
  /// <output.dir>/sample.h5 of a run with stop_after = "isotropic"): the run starts the shearing
  /// stage from it, after checking that its preparation keys and code version equal this config's
  /// (dem/sim/preparation.hpp). With restart = "auto" it is used only when output.dir holds no
  /// checkpoint of its own.
  std::string from_sample;
  /// With restart = "auto", when the caller has chosen the checkpoint (latest_good_checkpoint):
  /// auto_resolved = true, auto_checkpoint = the newest good one ("" = none is good) and the newer
  /// ones that failed their checks (path, reason). Once the run goes ahead they are renamed to
  /// <name>.corrupt (kept, never read again); a run that refuses its input leaves them.
  bool auto_resolved = false;
  std::string auto_checkpoint;
  std::vector<std::pair<std::string, std::string>> unusable_checkpoints;
};

/// Exit codes of the run.
inline constexpr int kExitHalted = 3;  ///< checkpointed and stopped (signal or step limit): resume with --restart
inline constexpr int kExitFault = 4;   ///< a numerical fault was diagnosed (FaultError); the last good checkpoint is kept
/// The storage of the output folder is full (StorageError): nothing is marked failed, the last good
/// checkpoint is kept; resume with --restart auto once there is room (sysexits' EX_IOERR).
inline constexpr int kExitStorage = 74;
/// Another solver holds the output folder (BusyError): nothing was done (sysexits' EX_TEMPFAIL).
inline constexpr int kExitBusy = 75;
inline constexpr double kFolderLockWaitS = 15.0;

/// Halt signals (SIGTERM, SIGINT, SIGUSR1): once installed, a signal does not end the process; it
/// is recorded, and a running TriaxialTest checkpoints and returns kExitHalted at its next step.
/// TriaxialTest::run installs them; a caller that runs many tests (the calibration's SimRunner)
/// installs them up front and asks pending_signal() between tests. The record is never cleared.
void install_halt_signal_handlers();
/// The last halt signal received (0: none).
int pending_signal();

class TriaxialTest {
 public:
  TriaxialTest(const Comm& comm, Config cfg, RunOptions opt);
  ~TriaxialTest();
  /// Run to the end (or the halt). Returns 0 when complete, kExitHalted when halted.
  int run();

  const TimeSeries& series() const { return series_; }  ///< rank 0
  Simulation& simulation() { return *sim_; }
  const Config& config() const { return cfg_; }
  std::string output_dir() const { return dir_; }
  const std::string& stage() const { return stage_name_; }
  /// The checkpoint written by the run (checkpoint_at_stop or a halt), "" when none; rank 0.
  const std::string& last_checkpoint() const { return last_ckpt_; }

 private:
  static bool holds_results(const std::string& dir);
  /// Collective: hold_folder_lock (io/folder_lock.hpp) of the output folder, waiting up to
  /// kFolderLockWaitS seconds; the destructor releases it.
  void lock_output_folder();
  void prepare_output_folder();
  void clear_output_folder();
  /// Rank 0 creates output.dir/snapshots and /checkpoints (after removing an earlier run's results
  /// when `clear`); a failure is an InputError on every rank.
  void make_output_folders(bool clear);
  SimSettings sim_settings(double dt) const;
  void load_state(CheckpointData& d);  ///< moves the contact history out of d
  void setup_new();
  void setup_restart(const std::string& path);
  void setup_from_sample(const std::string& path);
  void finish_stopped();
  void enter_stage(const std::string& name);
  void apply_stage_contacts();

  void observe(Simulation& sim);
  void record_row();
  void write_results(const std::string& status);
  void write_checkpoint_now(bool stage_done = false);
  /// A write failed and the storage of the output folder is full (reason): rank 0 removes the
  /// temporaries, keeps every committed file (the last good checkpoint), marks the test halted if
  /// the status can still be written, and StorageError is thrown (never a 'failed' status).
  [[noreturn]] void stop_on_full_storage(const std::string& what, const std::string& reason);
  void inject_fault();
  void progress(bool force);
  /// Collective. Ends a timing segment (a stage's end, a halt, the end of the run): appends one row
  /// to <output.dir>/timing.csv (stage, steps, wall seconds, particle-steps/s, ranks, the step's
  /// stage timers as the slowest rank's, and the time outside the step: results, checkpoints,
  /// statistics output) and prints it; the next segment starts now.
  void record_timing(const char* how);

  Comm comm_;
  Config cfg_;
  RunOptions opt_;
  std::string dir_;
  std::unique_ptr<Simulation> sim_;
  std::unique_ptr<StageController> stage_;
  std::string stage_name_;
  TimeSeries series_;
  std::vector<SnapshotInfo> snapshots_;
  // derived settings
  double d50_ = 0, rho_sand_ = 0, placement_ = 1, solid_volume_full_ = 0;
  Cadence cadence_;
  long n_particles_ = 0;
  // observation of the current step
  bool have_micro_ = false;
  std::vector<std::pair<std::string, double>> micro_cols_;
  std::vector<double> pdf_fn_, pdf_ft_;
  // progress / checkpoint timing (rank 0)
  double t_start_ = 0, t_stage_start_ = 0, t_last_progress_ = 0, t_last_ckpt_ = 0, t_last_results_ = 0;
  long step_at_start_ = 0;
  double t_segment_ = 0;  ///< start of the current timing segment (every rank)
  long step_segment_ = 0;
  std::string last_ckpt_;
  std::string sample_;             ///< the prepared sample this run sheared from ("": none)
  bool stopped_at_start_ = false;  ///< restarted from the finished stage that stop_after names
};

}  // namespace dem
