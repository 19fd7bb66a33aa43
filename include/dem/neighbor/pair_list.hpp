#pragma once
/// Verlet pair list with contact history stored beside the pairs (no hash look-up in the hot
/// loop), ordered so that the kernel's accumulation order is fixed by global ids, and the skin
/// monitor.
///
/// A pair is listed once per rank that owns at least one of its particles: owned-owned pairs
/// once, owned-ghost pairs on both ranks (each computes it from the lower id's side, with
/// bit-identical inputs, so both get the same bits). Ghost-ghost pairs are never listed.
#include <cstdint>
#include <vector>

#include "dem/contact/contact_law.hpp"
#include "dem/core/types.hpp"

namespace dem {

class ParticleStore;

/// Pairs (i, j) of local indices with id[i] < id[j], their history and last results.
///
/// Order (sort_pairs_by_id): by (id[i], id[j]). The kernel adds each pair's force to j and its
/// opposite to i in list order, so every particle receives its contributions in the order of its
/// partners' global ids: first the partners with smaller ids (the particle is j), then the larger
/// ones (it is i). The sum is therefore the same on any rank and with any local storage order
/// (ARCHITECTURE principle 6).
struct PairList {
  std::vector<std::int32_t> i, j;
  std::vector<ContactHistory> hist;
  std::vector<std::uint8_t> active;  ///< contact active (history valid)
  std::vector<std::uint8_t> type;    ///< ContactType of the pair (filled by sort_pairs_by_id)
  // results of the last contact-kernel call that stored them (valid where active and
  // results_current): the kernel writes them only on the steps that read them (issue 8,
  // "statistics only at output steps"; Simulation::step)
  std::vector<Vec3> F;    ///< force on j [N]
  std::vector<double> Fn; ///< elastic normal force [N]
  /// F and Fn are those of the last kernel call (false after a call with store_results = false,
  /// and after a rebuild until the next storing call). Readers check it (require_results).
  bool results_current = false;
  /// Kernel scratch, not state: the SIMD kernel's list of the touching pairs of the current call
  /// (never copied, migrated or read elsewhere).
  std::vector<std::int32_t> touching;

  std::size_t size() const { return i.size(); }
  /// Throws std::logic_error naming `reader` unless F and Fn are those of the last kernel call.
  void require_results(const char* reader) const;
  void clear();
  void resize_results();
  /// Append (a, b) ordered by global id.
  void add(std::int32_t a, std::int32_t b, const std::vector<ParticleId>& id) {
    if (id[a] < id[b]) { i.push_back(a); j.push_back(b); } else { i.push_back(b); j.push_back(a); }
  }
};

/// Counters of the last build (benchmarks, tests).
struct NeighborStats {
  std::size_t candidates = 0;  ///< distance tests
  std::size_t pairs = 0;
  std::size_t n_large = 0;     ///< particles searched from the large-particle level
  double bin_size = 0;
};

/// Build every pair with |xi - xj| < Ri + Rj + skin (at least one owned, each once) with a
/// two-level cell list: bins sized for the small particles (2 R_split + skin); particles with
/// R > R_split (the rubber among sand, size ratio ~3) search a wider stencil themselves, so the
/// small particles never scan the large reach. R_split = the largest radius <= 1.5 x median.
void build_pair_list(const ParticleStore& ps, double skin, PairList& out, NeighborStats* stats = nullptr);

/// Brute-force O(N^2) reference with the same rule (tests).
void build_pair_list_brute(const ParticleStore& ps, double skin, PairList& out);

/// Reorder the pairs by (id[i], id[j]) (counting sort on the id rank of i, then by j), and fill
/// their contact types. For a freshly built list: hist and active are reset, not reordered (the
/// rebuild attaches the history after the sort).
void sort_pairs_by_id(const ParticleStore& ps, PairList& pairs);

/// Particle-wall candidates: owned particles within R + skin of a wall at the rebuild, ordered by
/// particle then wall (the kernel adds them after all pair contributions, in that order).
struct WallContactList {
  std::vector<std::int32_t> p;       ///< local particle index
  std::vector<std::uint8_t> wall;    ///< wall index 0..5
  std::vector<ContactHistory> hist;
  std::vector<std::uint8_t> active;
  std::vector<Vec3> F;   ///< force on the particle [N]
  std::vector<Vec3> T;   ///< torque on the particle [N m]
  std::vector<double> Fn, kn;
  std::size_t size() const { return p.size(); }
  void clear();
  void resize_results();
};

/// Largest displacement of an owned particle since its x_ref (the last rebuild) [m].
double max_displacement(const ParticleStore& ps);

}  // namespace dem
