#pragma once
/// The contact kernel loops: every listed particle pair and every particle-wall candidate through
/// the law of contact_law.hpp. Kernels take what they touch as arguments and never call MPI.
#include <array>

#include "dem/contact/contact_law.hpp"
#include "dem/neighbor/pair_list.hpp"
#include "dem/walls/walls.hpp"

namespace dem {

class ParticleStore;
class Config;

/// Evaluate every pair: geometry and relative motion from i's (lower id's) side, history update,
/// results F (force on j) and Fn per pair. A pair that separates loses its history (SPEC §2).
/// Sets ps.f and ps.t of every local particle to the sum of its pair forces and torques, added in
/// pair-list order (partner-id order, see PairList).
void compute_pair_contacts(ParticleStore& ps, const ContactTable& table, double dt, PairList& pairs);

/// Parameters of each of the six walls (wall-particle column of Table 2; the platen-friction
/// effect may give the x walls their own friction).
using WallParams = std::array<ContactParams, kNumWalls>;

/// Whether the AVX2 pair kernel is used (CPU support, not disabled by the environment variable
/// DEM_NO_SIMD or set_simd(false)). It gives the same bits as the scalar kernel.
bool simd_enabled();
/// Switch the AVX2 kernel off/on (tests compare the two paths).
void set_simd(bool on);

/// Wall parameters from the config: Table 2's wall column for all six, and the platen-friction
/// effect (effects.platen.mu) on the x walls.
WallParams wall_params_from_config(const Config& cfg);

/// Evaluate every particle-wall candidate: add each active contact's force and torque to its
/// particle (after the pair contributions, in wall order) and its force on the wall and its
/// stiffness to `sums` (exact sums).
void compute_wall_contacts(ParticleStore& ps, const WallParams& params, const Walls& walls, double dt,
                           WallContactList& wl, WallSums& sums);

/// List the owned particles within R + skin of each wall (called at a neighbour rebuild).
void build_wall_list(const ParticleStore& ps, const Walls& walls, double skin, WallContactList& out);

}  // namespace dem
