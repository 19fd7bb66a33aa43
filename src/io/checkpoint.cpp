#include "dem/io/checkpoint.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "dem/core/bytes.hpp"
#include "dem/core/error.hpp"
#include "dem/io/h5.hpp"
#include "dem/io/storage.hpp"
#include "dem/parallel/h5_parallel.hpp"

namespace dem {

namespace {

std::uint64_t fnv1a(const void* p, std::size_t n, std::uint64_t h = 1469598103934665603ull) {
  const auto* c = static_cast<const unsigned char*>(p);
  for (std::size_t k = 0; k < n; ++k) {
    h ^= c[k];
    h *= 1099511628211ull;
  }
  return h;
}

/// Order-independent checksum: sums of the low and high 32-bit halves of every record's hash.
struct Checksum {
  long lo = 0, hi = 0;
  void add(std::uint64_t h) {
    lo += static_cast<long>(h & 0xffffffffu);
    hi += static_cast<long>(h >> 32);
  }
};

std::uint64_t hash_doubles(const double* d, std::size_t n, std::uint64_t seed) { return fnv1a(d, n * sizeof(double), seed); }

std::uint64_t particle_hash(std::int64_t id, std::uint8_t mat, const double* reals /* 12 */) {
  std::uint64_t h = fnv1a(&id, sizeof id);
  h = fnv1a(&mat, 1, h);
  return hash_doubles(reals, 12, h);
}

std::uint64_t record_hash(const std::int64_t* ids, const double* reals /* 6 */) {
  return hash_doubles(reals, 6, fnv1a(ids, 2 * sizeof(std::int64_t)));
}

std::uint64_t hash_string(const std::string& s, std::uint64_t h) {
  const std::uint64_t n = s.size();
  return fnv1a(s.data(), s.size(), fnv1a(&n, sizeof n, h));
}

/// Checksum of the metadata: everything but the records (issue 9: a flipped bit in a wall
/// position or the clock is caught as well).
long meta_hash(const CheckpointMeta& m, long flags) {
  std::uint64_t h = fnv1a(&m.step, sizeof m.step);
  const double r[4] = {m.time, m.dt, m.growth, m.ke_reference};
  h = hash_doubles(r, 4, h);
  h = fnv1a(&flags, sizeof flags, h);
  h = hash_doubles(m.wall_pos.data(), m.wall_pos.size(), h);
  h = hash_doubles(m.wall_vel.data(), m.wall_vel.size(), h);
  const std::uint64_t ns = m.stage_state.size();
  h = hash_doubles(m.stage_state.data(), m.stage_state.size(), fnv1a(&ns, sizeof ns, h));
  h = hash_string(m.stage, h);
  h = hash_string(m.config_toml, h);
  h = hash_string(m.code_version, h);
  return static_cast<long>(h & 0x7fffffffffffffffull);
}

constexpr long kStageDoneBit = 1L << 16;

long flags_of(const CheckpointMeta& m) {
  const StepFlags& f = m.flags;
  return (f.measure ? 1 : 0) | (f.observe ? 2 : 0) | (f.stop ? 4 : 0) | (f.snapshot ? 8 : 0) |
         (m.stage_done ? kStageDoneBit : 0);
}

}  // namespace

void write_checkpoint(const Simulation& sim, const CheckpointMeta& meta_in, const TimeSeries& series,
                      const std::string& path) {
  const Comm& comm = sim.comm();
  CheckpointMeta meta = meta_in;
  // stage state lives on rank 0
  comm.bcast_vector(meta.stage_state);
  const auto& ps = sim.particles();
  const std::size_t n = ps.n_owned();
  std::vector<std::int64_t> id(n);
  std::vector<std::uint8_t> mat(n);
  std::vector<double> reals(12 * n);  // radius0, mass, inertia, x3, v3, w3
  Checksum cs;
  for (std::size_t a = 0; a < n; ++a) {
    id[a] = ps.id[a];
    mat[a] = static_cast<std::uint8_t>(ps.mat[a]);
    double* r = &reals[12 * a];
    r[0] = ps.radius0[a]; r[1] = ps.mass[a]; r[2] = ps.inertia[a];
    for (int c = 0; c < 3; ++c) { r[3 + c] = ps.x[a][c]; r[6 + c] = ps.v[a][c]; r[9 + c] = ps.w[a][c]; }
    cs.add(particle_hash(id[a], mat[a], r));
  }
  std::vector<PairHistoryEntry> ph;
  std::vector<WallHistoryEntry> wh;
  sim.collect_history(ph, wh);
  std::vector<std::int64_t> pid(2 * ph.size()), wid(2 * wh.size());
  std::vector<double> pv(6 * ph.size()), wv(6 * wh.size());
  for (std::size_t k = 0; k < ph.size(); ++k) {
    pid[2 * k] = ph[k].lo; pid[2 * k + 1] = ph[k].hi;
    for (int c = 0; c < 3; ++c) { pv[6 * k + c] = ph[k].h.Fs[c]; pv[6 * k + 3 + c] = ph[k].h.Mr[c]; }
    cs.add(record_hash(&pid[2 * k], &pv[6 * k]));
  }
  for (std::size_t k = 0; k < wh.size(); ++k) {
    wid[2 * k] = wh[k].id; wid[2 * k + 1] = wh[k].wall;
    for (int c = 0; c < 3; ++c) { wv[6 * k + c] = wh[k].h.Fs[c]; wv[6 * k + 3 + c] = wh[k].h.Mr[c]; }
    cs.add(record_hash(&wid[2 * k], &wv[6 * k]));
  }
  std::vector<char> ts_bytes;
  if (comm.is_master()) ts_bytes = series.to_bytes();
  std::vector<std::uint8_t> ts(ts_bytes.begin(), ts_bytes.end());
  if (comm.is_master()) cs.add(fnv1a(ts.data(), ts.size()));  // one record, as the reader counts it
  const long cs_lo = comm.sum(cs.lo), cs_hi = comm.sum(cs.hi);

  const std::string tmp = path + ".tmp";
  try {
    ParallelH5Writer w(comm, tmp);
    w.attr("format", std::string(kCheckpointFormat));
    w.attr("format_version", kCheckpointVersion);
    w.attr("code_version", meta.code_version);
    w.attr("step", meta.step);
    w.attr("time", meta.time);
    w.attr("dt", meta.dt);
    w.attr("growth", meta.growth);
    w.attr("ke_reference", meta.ke_reference);
    w.attr("stage", meta.stage);
    w.attr("config", meta.config_toml);
    w.attr("checksum_lo", cs_lo);
    w.attr("checksum_hi", cs_hi);
    w.attr("n_ranks_written", static_cast<long>(comm.size()));
    const long flags = flags_of(meta);
    w.attr("flags", flags);
    w.attr("checksum_meta", meta_hash(meta, flags));
    std::vector<double> walls;
    if (comm.is_master()) {
      walls.insert(walls.end(), meta.wall_pos.begin(), meta.wall_pos.end());
      walls.insert(walls.end(), meta.wall_vel.begin(), meta.wall_vel.end());
    }
    w.write_rows("walls", walls, 1);
    std::vector<double> st = comm.is_master() ? meta.stage_state : std::vector<double>{};
    w.write_rows("stage_state", st, 1);
    w.write_rows("particles/id", id, 1);
    w.write_rows("particles/material", mat, 1);
    w.write_rows("particles/state", reals, 12);
    w.write_rows("history/pair_ids", pid, 2);
    w.write_rows("history/pair_values", pv, 6);
    w.write_rows("history/wall_ids", wid, 2);
    w.write_rows("history/wall_values", wv, 6);
    w.write_rows("timeseries_bytes", ts, 1);
    w.close();
  } catch (...) {
    // the partial file is never read; removing it gives its space back (a full device)
    if (comm.is_master()) remove_partial(tmp);
    throw;
  }
  comm.barrier();
  if (comm.is_master()) commit_file(tmp, path);
  comm.barrier();
}

CheckpointData read_checkpoint(const std::string& path) {
  H5File f = H5File::open_read(path);
  CheckpointData d;
  std::string fmt;
  try {
    fmt = f.attr_string("/", "format");
  } catch (const InputError&) {
    throw InputError("'" + path + "' is not a checkpoint of this solver (no 'format' attribute)");
  }
  if (fmt != kCheckpointFormat)
    throw InputError("'" + path + "' is a '" + fmt + "' file, not a '" + kCheckpointFormat + "'");
  const long ver = f.attr_long("/", "format_version");
  if (ver != kCheckpointVersion && ver != 1)
    throw InputError("'" + path + "' has checkpoint format version " + std::to_string(ver) +
                     "; this build reads versions 1 to " + std::to_string(kCheckpointVersion) +
                     " (written by code " + f.attr_string("/", "code_version") + ")");
  auto& m = d.meta;
  m.code_version = f.attr_string("/", "code_version");
  m.step = f.attr_long("/", "step");
  m.time = f.attr_double("/", "time");
  m.dt = f.attr_double("/", "dt");
  m.growth = f.attr_double("/", "growth");
  try {
    m.ke_reference = f.attr_double("/", "ke_reference");
  } catch (const InputError&) {
    m.ke_reference = -1;  // version 1
  }
  m.stage = f.attr_string("/", "stage");
  m.config_toml = f.attr_string("/", "config");
  const long flags = f.attr_long("/", "flags");
  m.flags.measure = flags & 1;
  m.flags.observe = flags & 2;
  m.flags.stop = flags & 4;
  m.flags.snapshot = flags & 8;
  m.stage_done = (flags & kStageDoneBit) != 0;
  const auto walls = f.read_double("walls");
  if (walls.size() != 2 * kNumWalls) throw InputError("'" + path + "': walls dataset has the wrong size");
  for (int k = 0; k < kNumWalls; ++k) { m.wall_pos[k] = walls[k]; m.wall_vel[k] = walls[kNumWalls + k]; }
  m.stage_state = f.read_double("stage_state");
  const auto id = f.read_int64("particles/id");
  const auto mat = f.read_uint8("particles/material");
  const auto reals = f.read_double("particles/state");
  if (mat.size() != id.size() || reals.size() != 12 * id.size())
    throw InputError("'" + path + "': particle datasets have inconsistent sizes (truncated?)");
  Checksum cs;
  d.particles.resize(id.size());
  for (std::size_t a = 0; a < id.size(); ++a) {
    const double* r = &reals[12 * a];
    if (mat[a] > 1) throw InputError("'" + path + "': particle " + std::to_string(id[a]) + " has an unknown material");
    auto& p = d.particles[a];
    p.id = id[a];
    p.mat = static_cast<Material>(mat[a]);
    p.radius0 = r[0]; p.mass = r[1]; p.inertia = r[2];
    p.x = Vec3(r[3], r[4], r[5]);
    p.v = Vec3(r[6], r[7], r[8]);
    p.w = Vec3(r[9], r[10], r[11]);
    cs.add(particle_hash(id[a], mat[a], r));
  }
  const auto pid = f.read_int64("history/pair_ids");
  const auto pv = f.read_double("history/pair_values");
  const auto wid = f.read_int64("history/wall_ids");
  const auto wv = f.read_double("history/wall_values");
  if (pv.size() != 3 * pid.size() || wv.size() != 3 * wid.size())
    throw InputError("'" + path + "': history datasets have inconsistent sizes (truncated?)");
  for (std::size_t k = 0; 2 * k < pid.size(); ++k) {
    PairHistoryEntry e;
    e.lo = pid[2 * k]; e.hi = pid[2 * k + 1];
    e.h.Fs = Vec3(pv[6 * k], pv[6 * k + 1], pv[6 * k + 2]);
    e.h.Mr = Vec3(pv[6 * k + 3], pv[6 * k + 4], pv[6 * k + 5]);
    d.pairs.push_back(e);
    cs.add(record_hash(&pid[2 * k], &pv[6 * k]));
  }
  for (std::size_t k = 0; 2 * k < wid.size(); ++k) {
    WallHistoryEntry e;
    e.id = wid[2 * k]; e.wall = wid[2 * k + 1];
    e.h.Fs = Vec3(wv[6 * k], wv[6 * k + 1], wv[6 * k + 2]);
    e.h.Mr = Vec3(wv[6 * k + 3], wv[6 * k + 4], wv[6 * k + 5]);
    d.walls.push_back(e);
    cs.add(record_hash(&wid[2 * k], &wv[6 * k]));
  }
  const auto ts = f.read_uint8("timeseries_bytes");
  cs.add(fnv1a(ts.data(), ts.size()));
  if (cs.lo != f.attr_long("/", "checksum_lo") || cs.hi != f.attr_long("/", "checksum_hi"))
    throw InputError("'" + path + "' fails its checksum (corrupt or modified)");
  if (ver >= 2 && meta_hash(m, flags) != f.attr_long("/", "checksum_meta"))
    throw InputError("'" + path + "' fails its metadata checksum (clock, walls, flags, stage or config corrupt or "
                     "modified)");
  d.series = TimeSeries::from_bytes(std::vector<char>(ts.begin(), ts.end()));
  return d;
}

std::vector<std::string> checkpoints_newest_first(const std::string& dir) {
  namespace fs = std::filesystem;
  std::vector<std::string> c;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return c;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind("ckpt_", 0) == 0 && e.path().extension() == ".h5") c.push_back(e.path().string());
  }
  std::sort(c.rbegin(), c.rend());
  return c;
}

std::string latest_good_checkpoint(const Comm& comm, const std::string& dir, std::string* config_toml,
                                   std::vector<std::pair<std::string, std::string>>* unusable) {
  std::vector<std::string> cands;
  if (comm.is_master()) cands = checkpoints_newest_first(dir);
  long n = static_cast<long>(cands.size());
  comm.bcast(&n, sizeof n);
  int bad = 0;
  for (long k = 0; k < n; ++k) {
    std::string path = comm.is_master() ? cands[static_cast<std::size_t>(k)] : std::string();
    comm.bcast_string(path);
    std::string why, cfg;
    try {
      cfg = read_checkpoint(path).meta.config_toml;
    } catch (const std::exception& e) {
      why = e.what();
    }
    // a file that one rank cannot use is not used by any
    if (comm.sum(why.empty() ? 0L : 1L) == 0) {
      if (comm.is_master() && bad > 0) {
        std::fprintf(stderr, "[dem] resuming from the previous good checkpoint %s\n", path.c_str());
        std::fflush(stderr);
      }
      if (config_toml) *config_toml = cfg;
      return path;
    }
    ++bad;
    if (comm.is_master() && why.empty()) why = "another rank cannot read it";
    comm.bcast_string(why);
    if (unusable) unusable->emplace_back(path, why);
    if (comm.is_master()) {
      std::fprintf(stderr, "[dem] checkpoint %s cannot be used: %s; trying the previous one\n", path.c_str(), why.c_str());
      std::fflush(stderr);
    }
  }
  if (bad > 0 && comm.is_master()) {
    std::fprintf(stderr, "[dem] no good checkpoint is left in %s\n", dir.c_str());
    std::fflush(stderr);
  }
  return "";
}

std::string latest_checkpoint(const std::string& dir) {
  const std::vector<std::string> c = checkpoints_newest_first(dir);
  return c.empty() ? "" : c.front();
}

}  // namespace dem
