#pragma once
/// Reading a packing written by another code, so that our solver and a peer (LAMMPS, LIGGGHTS)
/// start from the same particles: a LAMMPS data file of atom style sphere
/// ("id type diameter density x y z" rows under "Atoms"), and a walls file "xlo xhi ylo yhi zlo zhi".
#include <string>
#include <vector>

#include "dem/sim/simulation.hpp"

namespace dem {

struct Packing {
  std::vector<Simulation::InitialParticle> particles;  ///< material sand unless the type maps to rubber
  Box data_box;                                        ///< the data file's box
};

/// Read a LAMMPS data file (atom style sphere). Atom types listed in `rubber_types` become rubber.
/// Ids are kept. Throws InputError naming the file and line on a malformed row.
Packing read_lammps_data(const std::string& path, const std::vector<int>& rubber_types = {});

/// Read "xlo xhi ylo yhi zlo zhi" (metres) into walls.
Walls read_walls_file(const std::string& path);

}  // namespace dem
