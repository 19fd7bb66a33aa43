#pragma once
/// Contact history keyed by global ids (docs/physics.md §2): (lower id, higher id) for pairs, (id, wall) for
/// wall contacts. Used only at neighbour rebuilds, migrations and checkpoints; the hot loop keeps
/// the history beside the pair list.
#include <cstdint>
#include <vector>

#include "dem/contact/contact_law.hpp"
#include "dem/neighbor/pair_list.hpp"

namespace dem {

class ParticleStore;

struct PairHistoryEntry {
  ParticleId lo, hi;
  ContactHistory h;
};
struct WallHistoryEntry {
  ParticleId id;
  std::int64_t wall;
  ContactHistory h;
};

/// Contact histories of one rebuild, as sorted arrays of (key, history): 64 bytes per contact,
/// no hash nodes. Entries are added (collect, insert), then sealed once (sorted by key, a
/// duplicate key keeps its first entry, as std::map::emplace would); look-ups and attach read the
/// sealed arrays by binary search. release() gives the memory back between rebuilds.
class HistoryMap {
 public:
  void clear() { pairs_.clear(); walls_.clear(); n_sorted_pairs_ = n_sorted_walls_ = 0; sealed_ = false; }
  /// clear() and free the arrays (the history lives in the pair lists between rebuilds).
  void release();
  void reserve(std::size_t n) { pairs_.reserve(n); }
  void insert(const PairHistoryEntry& e);
  void insert(const WallHistoryEntry& e);
  /// Sealed maps only (attach seals).
  const ContactHistory* find_pair(ParticleId a, ParticleId b) const;
  const ContactHistory* find_wall(ParticleId id, int wall) const;
  std::size_t n_pairs() const { seal(); return pairs_.size(); }
  std::size_t n_walls() const { seal(); return walls_.size(); }

  /// Add every active contact of the lists (ids from ps).
  void collect(const ParticleStore& ps, const PairList& pairs, const WallContactList& walls);
  /// Give every listed pair / wall candidate its stored history (active) or none (inactive).
  void attach(const ParticleStore& ps, PairList& pairs, WallContactList& walls) const;

  /// Every entry added so far (duplicates included until sealed), in no fixed order.
  template <class F>
  void for_each_pair(F&& f) const { for (const auto& e : pairs_) f(e); }
  template <class F>
  void for_each_wall(F&& f) const { for (const auto& e : walls_) f(e); }

  /// Entries sorted by key (checkpoints: the same file content on any rank count).
  std::vector<PairHistoryEntry> pair_entries() const { seal(); return pairs_; }
  std::vector<WallHistoryEntry> wall_entries() const { seal(); return walls_; }

 private:
  /// Sort and de-duplicate the entries added since the last seal (const: a cache of the order).
  void seal() const;
  mutable std::vector<PairHistoryEntry> pairs_;
  mutable std::vector<WallHistoryEntry> walls_;
  mutable std::size_t n_sorted_pairs_ = 0, n_sorted_walls_ = 0;  ///< sorted, duplicate-free prefix
  mutable bool sealed_ = false;
};

}  // namespace dem
