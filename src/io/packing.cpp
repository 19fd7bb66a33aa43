#include "dem/io/packing.hpp"

#include <algorithm>
#include <fstream>
#include <sstream>

#include "dem/core/error.hpp"

namespace dem {

Packing read_lammps_data(const std::string& path, const std::vector<int>& rubber_types) {
  std::ifstream in(path);
  if (!in) throw InputError("packing file '" + path + "' cannot be opened");
  Packing p;
  std::string line;
  long n_atoms = -1, lineno = 0;
  bool atoms = false;
  while (std::getline(in, line)) {
    ++lineno;
    if (lineno == 1) continue;  // the title line: LAMMPS always skips it (it may hold any words)
    const auto hash = line.find('#');
    const std::string body = hash == std::string::npos ? line : line.substr(0, hash);
    std::istringstream ss(body);
    if (!atoms) {
      if (body.find("atoms") != std::string::npos && n_atoms < 0) ss >> n_atoms;
      for (int a = 0; a < 3; ++a) {
        const std::string key = std::string(1, "xyz"[a]) + "lo";
        if (body.find(key) != std::string::npos) {
          std::istringstream b(body);
          b >> p.data_box.lo[a] >> p.data_box.hi[a];
        }
      }
      if (body.rfind("Atoms", 0) == 0) atoms = true;
      continue;
    }
    long id;
    int type;
    double d, rho, x, y, z;
    if (!(ss >> id)) continue;  // blank line
    if (!(ss >> type >> d >> rho >> x >> y >> z))
      throw InputError(path + ":" + std::to_string(lineno) + ": expected 'id type diameter density x y z'");
    if (!(d > 0) || !(rho > 0))
      throw InputError(path + ":" + std::to_string(lineno) + ": diameter and density must be positive");
    Simulation::InitialParticle q;
    q.id = id;
    q.mat = std::find(rubber_types.begin(), rubber_types.end(), type) != rubber_types.end() ? Material::Rubber
                                                                                            : Material::Sand;
    q.radius0 = 0.5 * d;
    q.mass = sphere_mass(rho, q.radius0);
    q.inertia = sphere_inertia(q.mass, q.radius0);
    q.x = Vec3(x, y, z);
    q.v = q.w = Vec3::Zero();
    p.particles.push_back(q);
    if (n_atoms >= 0 && static_cast<long>(p.particles.size()) == n_atoms) break;
  }
  if (!atoms) throw InputError(path + ": no 'Atoms' section");
  if (n_atoms >= 0 && static_cast<long>(p.particles.size()) != n_atoms)
    throw InputError(path + ": header says " + std::to_string(n_atoms) + " atoms but " +
                     std::to_string(p.particles.size()) + " were read (truncated?)");
  return p;
}

Walls read_walls_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("walls file '" + path + "' cannot be opened");
  Box b;
  if (!(in >> b.lo[0] >> b.hi[0] >> b.lo[1] >> b.hi[1] >> b.lo[2] >> b.hi[2]))
    throw InputError(path + ": expected 'xlo xhi ylo yhi zlo zhi'");
  for (int a = 0; a < 3; ++a)
    if (!(b.hi[a] > b.lo[a])) throw InputError(path + ": wall " + "xyz"[a] + "hi must exceed " + "xyz"[a] + "lo");
  return Walls::from_box(b);
}

}  // namespace dem
