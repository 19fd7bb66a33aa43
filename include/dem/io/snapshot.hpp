#pragma once
/// Snapshots of particles and contacts (issue 4 item 4, issue 5 item 6): one HDF5 file per
/// snapshot, gathered to rank 0, written atomically, plus an XDMF index so ParaView opens the
/// series (particles as a Polyvertex point cloud with radius, material, velocity, spin, id).
/// Rows are in id order (contacts in (lower id, higher id) order), whatever the rank count.
#include <string>
#include <vector>

namespace dem {

class Simulation;

struct SnapshotInfo {
  std::string file;  ///< path relative to the output folder
  std::string label;
  double time = 0, eps1 = 0;
  long step = 0;
  long n_particles = 0, n_contacts = 0;
};

/// Collective: write `dir/rel_path`. Returns the info (valid on rank 0).
SnapshotInfo write_snapshot(const Simulation& sim, const std::string& dir, const std::string& rel_path,
                            const std::string& label, double eps1);
/// Rank 0: write dir/snapshots.xdmf for the given snapshots.
void write_xdmf(const std::string& dir, const std::vector<SnapshotInfo>& snaps);

}  // namespace dem
