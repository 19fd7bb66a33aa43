#pragma once
/// One solver per output folder: rank 0 holds an exclusive flock on the folder itself (its open
/// directory; no file is added to it) from before the run reads anything there until the process
/// ends or the lock is released. A second solver on the same folder (a run started by hand, a
/// rank that a killed mpirun left behind) waits for it, then gives up with BusyError.
#include <string>

#include "dem/parallel/comm.hpp"

namespace dem {

/// Collective. Rank 0 takes the lock of `dir` when the folder exists (a folder that does not exist
/// yet holds nothing to protect: call again once it is made); a folder this process holds already
/// returns at once. A lock held elsewhere is waited for up to wait_s seconds (a line on stderr
/// unless quiet), then BusyError on every rank.
void hold_folder_lock(const Comm& comm, const std::string& dir, double wait_s, bool quiet);
/// Rank 0 releases the lock of `dir` if this process holds it.
void release_folder_lock(const std::string& dir);

}  // namespace dem
