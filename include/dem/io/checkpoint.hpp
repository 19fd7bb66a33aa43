#pragma once
/// Checkpoint / restart in HDF5 (issue 4 item 5, issue 9 item 3). A checkpoint holds everything
/// the run needs to continue bit for bit: particles (with ids, masses, radii, x, v, w), every
/// active contact history (pairs once, wall contacts), walls (positions, velocities), the clock,
/// the flags decided for the next step, the test stage and its controller state, the time
/// series so far, and the full config. It is written collectively (parallel HDF5) to a temporary
/// file, then renamed, and carries an order-independent checksum of its records that is verified
/// on reading. It can be read at any rank count.
#include <array>
#include <string>
#include <utility>
#include <vector>

#include "dem/contact/history_map.hpp"
#include "dem/io/timeseries.hpp"
#include "dem/sim/simulation.hpp"

namespace dem {

inline constexpr const char* kCheckpointFormat = "dem-triaxial-checkpoint";
/// 2: the metadata (clock, walls, flags, stage state, config) is covered by a checksum too
/// (attribute checksum_meta). Version 1 files (no metadata checksum) are still read.
inline constexpr long kCheckpointVersion = 2;

struct CheckpointMeta {
  long step = 0;
  double time = 0;
  double dt = 0;
  double growth = 1;
  std::array<double, kNumWalls> wall_pos{}, wall_vel{};
  StepFlags flags;
  std::string config_toml;
  std::string stage;
  std::vector<double> stage_state;
  std::string code_version;
  double ke_reference = -1;  ///< the fault detector's kinetic-energy reference (issue 9; -1: none)
  /// The stage's stop criterion was met and its last step done: the run continues with the next
  /// stage (a prepared sample when stage = isotropic). Stored as bit 16 of the flags attribute, so
  /// it is covered by the metadata checksum; files without it read as false.
  bool stage_done = false;
};

struct CheckpointData {
  CheckpointMeta meta;
  std::vector<Simulation::InitialParticle> particles;
  std::vector<PairHistoryEntry> pairs;
  std::vector<WallHistoryEntry> walls;
  TimeSeries series;
};

/// Collective. `series` is used on rank 0 only. Writes `path` atomically (path.tmp, rename).
void write_checkpoint(const Simulation& sim, const CheckpointMeta& meta, const TimeSeries& series,
                      const std::string& path);
/// Read on any rank (every rank reads the whole file). Throws InputError naming the file when
/// it is missing, not HDF5, of another format or version, truncated, or fails its checksum.
CheckpointData read_checkpoint(const std::string& path);

/// The newest checkpoint in a folder (ckpt_*.h5, the name of a whole file: written as .tmp and
/// renamed), or "" when there is none. Not read: it may still fail its checksum.
std::string latest_checkpoint(const std::string& dir);
/// The ckpt_*.h5 files of a folder, newest first.
std::vector<std::string> checkpoints_newest_first(const std::string& dir);
/// Collective. The newest checkpoint in `dir` that every rank reads with its checksums verified
/// (its config into *config_toml), or "" when none does. Each newer one that fails is named on rank
/// 0's stderr with the reason and listed in *unusable (path, reason; on every rank); the folder is
/// not changed here (TriaxialTest sets them aside as <name>.corrupt once its run goes ahead).
std::string latest_good_checkpoint(const Comm& comm, const std::string& dir, std::string* config_toml = nullptr,
                                   std::vector<std::pair<std::string, std::string>>* unusable = nullptr);

}  // namespace dem
