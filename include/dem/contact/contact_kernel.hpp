#pragma once
/// The contact kernel loops: every listed particle pair and every particle-wall candidate through
/// the law of contact_law.hpp. Kernels take what they touch as arguments and never call MPI.
#include <array>

#include "dem/contact/contact_law.hpp"
#include "dem/neighbor/pair_list.hpp"
#include "dem/walls/walls.hpp"

namespace dem {

class ParticleStore;

/// Evaluate every pair: geometry and relative motion from i's (lower id's) side, history update,
/// results F (on j), Ti, Tj, Fn, kn. A pair that separates loses its history (SPEC §2).
void compute_pair_contacts(const ParticleStore& ps, const ContactTable& table, double dt, PairList& pairs);

/// Parameters of each of the six walls (wall-particle column of Table 2; the platen-friction
/// effect may give the x walls their own friction).
using WallParams = std::array<ContactParams, kNumWalls>;

/// Evaluate every particle-wall candidate and add each active contact's force on the wall and its
/// stiffness to `sums` (exact sums).
void compute_wall_contacts(const ParticleStore& ps, const WallParams& params, const Walls& walls, double dt,
                           WallContactList& wl, WallSums& sums);

/// List the owned particles within R + skin of each wall (called at a neighbour rebuild).
void build_wall_list(const ParticleStore& ps, const Walls& walls, double skin, WallContactList& out);

}  // namespace dem
