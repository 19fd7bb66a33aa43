#pragma once
/// Spatial subdomains: the cell -> rank map, particle migration with the contact history of
/// every contact the particle has (issue 3 item 3), and the halo plan that builds ghosts within
/// R + R_max + skin of another rank's cells and refreshes them every step (item 2).
///
/// Why one layer of ghosts is enough for any map (bricks or METIS parts): cells have an edge of at
/// least 2 R_max + skin, so every cell a particle can interact with lies in its 27-cell stencil.
#include <memory>
#include <string>
#include <vector>

#include "dem/contact/history_map.hpp"
#include "dem/neighbor/pair_list.hpp"
#include "dem/parallel/comm.hpp"
#include "dem/parallel/decomposition.hpp"

namespace dem {

class ParticleStore;

/// Communication plan of the ghosts, built once per rebuild and reused every step.
struct HaloPlan {
  std::vector<int> peers;                           ///< neighbour ranks (symmetric)
  std::vector<std::vector<std::int32_t>> send_idx;  ///< per peer: owned slots to copy
  std::vector<std::size_t> recv_begin, recv_count;  ///< per peer: ghost slots
  std::vector<std::vector<char>> send_buf;          ///< reused buffers
};

/// Counters for benchmarks and tests.
struct DomainStats {
  long ghosts = 0;          ///< ghosts held by this rank
  long ghosts_sent = 0;     ///< copies sent per forward
  long forward_bytes = 0;   ///< bytes sent per forward
  long messages = 0;        ///< messages per forward
  long migrated = 0;        ///< particles sent in the last migration
  long repartitions = 0;
};

class Domain {
 public:
  Domain(Comm comm, const std::string& method);
  const Comm& comm() const { return comm_; }
  const Decomposition& decomposition() const { return *decomp_; }

  /// Define the grid over `region` (cells >= reach) and partition it; weights per cell (global,
  /// identical on every rank) or empty for uniform. Collective; rank 0 partitions, broadcast.
  void partition(const Box& region, double reach, const std::vector<double>& weights);
  const CellGrid& grid() const { return grid_; }
  const std::vector<int>& owner_map() const { return owner_; }
  int owner(const Vec3& x) const { return owner_[grid_.cell_of(x)]; }

  /// Global cost per cell (owned particles + pairs) summed over ranks (collective).
  std::vector<double> cell_costs(const ParticleStore& ps, const PairList& pairs) const;
  /// Imbalance of the current map under per-cell costs.
  double current_imbalance(const std::vector<double>& costs) const;

  /// Move owned particles whose position maps to another rank there, with the history of all
  /// their active contacts. `hist` must hold every active contact of the local lists on entry
  /// (HistoryMap::collect); on return it also holds what arrived. `all` = exchange with every
  /// rank (after a repartition), else with the halo neighbours only. Ghosts must be cleared.
  void migrate(ParticleStore& ps, HistoryMap& hist, bool all);

  /// Append ghosts: owned particles within R_p + extra of a cell owned by another rank, where
  /// extra = R_max + skin. Builds the halo plan.
  void build_ghosts(ParticleStore& ps, double extra);
  /// Copy x, v, w (and radius when asked) from owners to ghosts.
  void forward(ParticleStore& ps, bool with_radius = false);

  const HaloPlan& plan() const { return plan_; }
  const DomainStats& stats() const { return stats_; }
  DomainStats& stats() { return stats_; }

 private:
  std::vector<int> neighbour_ranks() const;
  Comm comm_;
  std::unique_ptr<Decomposition> decomp_;
  CellGrid grid_;
  std::vector<int> owner_;
  HaloPlan plan_;
  DomainStats stats_;
};

}  // namespace dem
