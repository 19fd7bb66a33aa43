#include "dem/parallel/domain.hpp"

#include <algorithm>
#include <set>
#include <unordered_map>

#include "dem/core/bytes.hpp"
#include "dem/core/error.hpp"
#include "dem/particles/particle_store.hpp"

namespace dem {

Domain::Domain(Comm comm, const std::string& method) : comm_(std::move(comm)), decomp_(make_decomposition(method)) {}

void Domain::partition(const Box& region, double reach, const std::vector<double>& weights) {
  grid_ = CellGrid::covering(region, reach);
  std::vector<int> map;
  std::string err;
  if (comm_.is_master()) {
    try {
      std::vector<double> w = weights;
      if (static_cast<int>(w.size()) != grid_.ncells()) w.assign(grid_.ncells(), 1.0);
      map = decomp_->partition(grid_, w, comm_.size());
    } catch (const std::exception& e) {
      err = e.what();
    }
  }
  comm_.bcast_string(err);
  if (!err.empty()) throw InputError(err);
  comm_.bcast_vector(map);
  owner_ = std::move(map);
  ++stats_.repartitions;
}

std::vector<double> Domain::cell_costs(const ParticleStore& ps, const PairList& pairs) const {
  std::vector<long> c(grid_.ncells(), 0);
  for (std::size_t a = 0; a < ps.n_owned(); ++a) c[grid_.cell_of(ps.x[a])] += 1;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const std::int32_t a = static_cast<std::size_t>(pairs.i[k]) < ps.n_owned() ? pairs.i[k] : pairs.j[k];
    c[grid_.cell_of(ps.x[a])] += 1;
  }
  const auto g = comm_.sum(c);
  return std::vector<double>(g.begin(), g.end());
}

double Domain::current_imbalance(const std::vector<double>& costs) const {
  return imbalance(owner_, costs, comm_.size());
}

std::vector<int> Domain::neighbour_ranks() const {
  std::set<int> nb;
  const int me = comm_.rank();
  for (int c = 0; c < grid_.ncells(); ++c) {
    if (owner_[c] != me) continue;
    const auto k = grid_.coord_of(c);
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int x = k[0] + dx, y = k[1] + dy, z = k[2] + dz;
          if (x < 0 || y < 0 || z < 0 || x >= grid_.dim[0] || y >= grid_.dim[1] || z >= grid_.dim[2]) continue;
          const int o = owner_[grid_.index(x, y, z)];
          if (o != me) nb.insert(o);
        }
  }
  return {nb.begin(), nb.end()};
}

namespace {

void put_particle(ByteWriter& w, const ParticleStore& ps, std::size_t a) {
  w.put(ps.id[a]);
  w.put(ps.mat[a]);
  w.put(ps.radius[a]);
  w.put(ps.radius0[a]);
  w.put(ps.mass[a]);
  w.put(ps.inertia[a]);
  w.put(ps.x[a]);
  w.put(ps.v[a]);
  w.put(ps.w[a]);
}

void put_hist(ByteWriter& w, const ContactHistory& h) {
  w.put(h.Fs);
  w.put(h.Mr);
}
ContactHistory get_hist(ByteReader& r) {
  ContactHistory h;
  h.Fs = r.get<Vec3>();
  h.Mr = r.get<Vec3>();
  return h;
}

}  // namespace

void Domain::migrate(ParticleStore& ps, HistoryMap& hist, bool all) {
  if (ps.n_ghost() != 0) throw Error("internal: migrate with ghosts present");
  const int me = comm_.rank(), np = comm_.size();
  std::vector<int> peers;
  if (all) {
    for (int r = 0; r < np; ++r)
      if (r != me) peers.push_back(r);
  } else {
    peers = neighbour_ranks();
  }
  std::vector<int> peer_slot(np, -1);
  for (std::size_t k = 0; k < peers.size(); ++k) peer_slot[peers[k]] = static_cast<int>(k);

  const std::size_t nown = ps.n_owned();
  std::vector<char> keep(nown, 1);
  std::vector<std::vector<std::int32_t>> leaving(peers.size());
  std::unordered_map<ParticleId, int> leaving_slot;  // id -> peer slot
  for (std::size_t a = 0; a < nown; ++a) {
    const int d = owner(ps.x[a]);
    if (d != me) {
      const int s = peer_slot[d];
      if (s < 0)
        throw Error("internal: particle " + std::to_string(ps.id[a]) + " moved to non-neighbour rank " +
                    std::to_string(d));
      leaving[s].push_back(static_cast<std::int32_t>(a));
      leaving_slot.emplace(ps.id[a], s);
      keep[a] = 0;
    }
  }
  // History entries travelling with each leaving particle (both ends of a pair may leave).
  std::vector<std::vector<PairHistoryEntry>> ph(peers.size());
  std::vector<std::vector<WallHistoryEntry>> wh(peers.size());
  if (!leaving_slot.empty()) {
    hist.for_each_pair([&](const PairHistoryEntry& e) {
      const auto a = leaving_slot.find(e.lo), b = leaving_slot.find(e.hi);
      if (a != leaving_slot.end()) ph[a->second].push_back(e);
      if (b != leaving_slot.end() && (a == leaving_slot.end() || a->second != b->second)) ph[b->second].push_back(e);
    });
    hist.for_each_wall([&](const WallHistoryEntry& e) {
      const auto a = leaving_slot.find(e.id);
      if (a != leaving_slot.end()) wh[a->second].push_back(e);
    });
  }
  std::vector<std::vector<char>> send(peers.size());
  long migrated = 0;
  for (std::size_t s = 0; s < peers.size(); ++s) {
    ByteWriter w(send[s]);
    w.put(static_cast<std::uint64_t>(leaving[s].size()));
    for (std::int32_t a : leaving[s]) put_particle(w, ps, a);
    w.put(static_cast<std::uint64_t>(ph[s].size()));
    for (const auto& e : ph[s]) { w.put(e.lo); w.put(e.hi); put_hist(w, e.h); }
    w.put(static_cast<std::uint64_t>(wh[s].size()));
    for (const auto& e : wh[s]) { w.put(e.id); w.put(e.wall); put_hist(w, e.h); }
    migrated += static_cast<long>(leaving[s].size());
  }
  const auto recv = comm_.exchange(peers, send);
  ps.compact_owned(keep);
  for (const auto& buf : recv) {
    ByteReader r(buf);
    const auto n = r.get<std::uint64_t>();
    for (std::uint64_t q = 0; q < n; ++q) {
      const auto id = r.get<ParticleId>();
      const auto m = r.get<Material>();
      const double rad = r.get<double>(), rad0 = r.get<double>(), ms = r.get<double>(), in = r.get<double>();
      const Vec3 x = r.get<Vec3>(), v = r.get<Vec3>(), w = r.get<Vec3>();
      ps.add_owned_raw(id, m, rad, rad0, ms, in, x, v, w);
    }
    const auto npair = r.get<std::uint64_t>();
    for (std::uint64_t q = 0; q < npair; ++q) {
      PairHistoryEntry e;
      e.lo = r.get<ParticleId>();
      e.hi = r.get<ParticleId>();
      e.h = get_hist(r);
      hist.insert(e);
    }
    const auto nwall = r.get<std::uint64_t>();
    for (std::uint64_t q = 0; q < nwall; ++q) {
      WallHistoryEntry e;
      e.id = r.get<ParticleId>();
      e.wall = r.get<std::int64_t>();
      e.h = get_hist(r);
      hist.insert(e);
    }
  }
  stats_.migrated = migrated;
}

void Domain::build_ghosts(ParticleStore& ps, double extra) {
  if (ps.n_ghost() != 0) throw Error("internal: build_ghosts with ghosts present");
  const int me = comm_.rank();
  plan_ = HaloPlan{};
  plan_.peers = neighbour_ranks();
  const std::size_t npeer = plan_.peers.size();
  std::vector<int> peer_slot(comm_.size(), -1);
  for (std::size_t k = 0; k < npeer; ++k) peer_slot[plan_.peers[k]] = static_cast<int>(k);
  plan_.send_idx.assign(npeer, {});
  const std::size_t nown = ps.n_owned();
  std::vector<int> seen;
  for (std::size_t a = 0; a < nown; ++a) {
    const auto k = grid_.coord(ps.x[a]);
    const double reach = ps.radius[a] + extra;
    seen.clear();
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int x = k[0] + dx, y = k[1] + dy, z = k[2] + dz;
          if (x < 0 || y < 0 || z < 0 || x >= grid_.dim[0] || y >= grid_.dim[1] || z >= grid_.dim[2]) continue;
          const int c = grid_.index(x, y, z);
          const int o = owner_[c];
          if (o == me || std::find(seen.begin(), seen.end(), o) != seen.end()) continue;
          if (distance_to_box(ps.x[a], grid_.cell_box(c)) <= reach) {
            seen.push_back(o);
            plan_.send_idx[peer_slot[o]].push_back(static_cast<std::int32_t>(a));
          }
        }
  }
  std::vector<std::vector<char>> send(npeer);
  long sent = 0;
  for (std::size_t s = 0; s < npeer; ++s) {
    ByteWriter w(send[s]);
    w.put(static_cast<std::uint64_t>(plan_.send_idx[s].size()));
    for (std::int32_t a : plan_.send_idx[s]) put_particle(w, ps, a);
    sent += static_cast<long>(plan_.send_idx[s].size());
  }
  const auto recv = comm_.exchange(plan_.peers, send);
  plan_.recv_begin.assign(npeer, 0);
  plan_.recv_count.assign(npeer, 0);
  for (std::size_t s = 0; s < npeer; ++s) {
    ByteReader r(recv[s]);
    const auto n = r.get<std::uint64_t>();
    plan_.recv_begin[s] = ps.size();
    plan_.recv_count[s] = n;
    for (std::uint64_t q = 0; q < n; ++q) {
      const auto id = r.get<ParticleId>();
      const auto m = r.get<Material>();
      const double rad = r.get<double>(), rad0 = r.get<double>(), ms = r.get<double>();
      (void)r.get<double>();
      const Vec3 x = r.get<Vec3>(), v = r.get<Vec3>(), w = r.get<Vec3>();
      ps.add_ghost(id, m, rad, rad0, ms, x, v, w);
    }
  }
  plan_.send_buf.assign(npeer, {});
  stats_.ghosts = static_cast<long>(ps.n_ghost());
  stats_.ghosts_sent = sent;
  stats_.forward_bytes = sent * static_cast<long>(3 * sizeof(Vec3));
  stats_.messages = static_cast<long>(npeer);
}

void Domain::forward(ParticleStore& ps, bool with_radius) {
  const std::size_t npeer = plan_.peers.size();
  if (npeer == 0) return;
  for (std::size_t s = 0; s < npeer; ++s) {
    auto& b = plan_.send_buf[s];
    b.clear();
    ByteWriter w(b);
    for (std::int32_t a : plan_.send_idx[s]) {
      w.put(ps.x[a]);
      w.put(ps.v[a]);
      w.put(ps.w[a]);
      if (with_radius) w.put(ps.radius[a]);
    }
  }
  const auto recv = comm_.exchange(plan_.peers, plan_.send_buf);
  for (std::size_t s = 0; s < npeer; ++s) {
    ByteReader r(recv[s]);
    for (std::size_t q = 0; q < plan_.recv_count[s]; ++q) {
      const std::size_t g = plan_.recv_begin[s] + q;
      ps.x[g] = r.get<Vec3>();
      ps.v[g] = r.get<Vec3>();
      ps.w[g] = r.get<Vec3>();
      if (with_radius) ps.radius[g] = r.get<double>();
    }
  }
}

}  // namespace dem
