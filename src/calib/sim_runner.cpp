#include "dem/calib/sim_runner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <numeric>
#include <optional>
#include <sstream>

#include "dem/core/error.hpp"
#include "dem/io/checkpoint.hpp"
#include "dem/io/h5.hpp"
#include "dem/sim/stages.hpp"
#include "dem/sim/triaxial_test.hpp"

namespace dem::calib {

namespace fs = std::filesystem;

namespace {

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

ConfigValue value_of(const Config& c, const ConfigKey& k) {
  switch (k.kind) {
    case ValueKind::Bool: return c.get_bool(k.key);
    case ValueKind::Int: return c.get_int(k.key);
    case ValueKind::Real: return c.get_real(k.key);
    case ValueKind::String: return c.get_string(k.key);
    case ValueKind::RealList: return c.get_list(k.key);
    default: return c.get_table(k.key);
  }
}

bool starts(const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; }

/// Keys that cannot change a result (where files go, how often progress/stats/checkpoints are written).
bool result_neutral(const std::string& key) {
  return key == "output.dir" || key == "output.csv" || key == "output.progress_seconds" || starts(key, "checkpoint.") ||
         starts(key, "stats.");
}

/// Keys added after the cache epoch whose default reproduces the behaviour from before they existed
/// (rearrange.unbalanced_tol = 0: the fixed rearrangement step count). At their default they are
/// left out of the cache key, so that results cached before they existed stay valid; any other value
/// is part of the key. Changing one's default value bumps kCacheEpoch.
bool neutral_at_default(const std::string& key) { return key == "rearrange.unbalanced_tol"; }

/// The text a cache key hashes: the whole config (Config::to_toml) without the neutral_at_default
/// keys that are at their default.
std::string key_toml(const Config& c) {
  const Config defaults;
  return c.to_toml(false, [&](const ConfigKey& k) {
    return neutral_at_default(k.key) && value_of(c, k) == value_of(defaults, k);
  });
}

std::string fmt17(double x) {
  std::ostringstream o;
  o << std::setprecision(17) << x;
  return o.str();
}

/// Settings every loop simulation gets: no checkpoints, snapshots or progress; results in `dir`.
void quiet_settings(Config& cfg, const std::string& dir) {
  cfg.set("output.dir", dir);
  cfg.set("output.csv", false);
  cfg.set("output.progress_seconds", 0.0);
  cfg.set("checkpoint.interval_steps", 0L);
  cfg.set("checkpoint.interval_minutes", 0.0);
  cfg.set("shear.snapshot_strains_pct", std::vector<double>{});
}

}  // namespace

std::string hash_hex(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  std::ostringstream o;
  o << std::hex << std::setw(16) << std::setfill('0') << h;
  return o.str();
}

std::string request_key(const SimRequest& r) {
  Config c = r.cfg;
  const Config defaults;
  for (const auto& k : config_schema())
    if (result_neutral(k.key)) c.set(k.key, value_of(defaults, k));
  std::ostringstream o;
  o << "epoch=" << kCacheEpoch << "\nkind=" << (r.kind == SimKind::Shear ? "shear" : "iso") << "\nlevels=";
  for (double p : r.p_levels_kPa) o << fmt17(p) << ",";
  o << "\n" << key_toml(c);
  return hash_hex(o.str());
}

Config rearrangement_config(const Config& cfg) {
  Config r;
  for (const auto& k : config_schema()) {
    if (starts(k.key, "sample.") || starts(k.key, "rearrange.") || starts(k.key, "integration.") ||
        starts(k.key, "neighbor.") || starts(k.key, "faults."))
      r.set(k.key, value_of(cfg, k));
  }
  return r;
}

void write_result_file(const std::string& path, const SimResult& r) {
  std::ostringstream o;
  o << std::setprecision(17);
  o << "# dem_calibrate simulation result\n";
  o << "# format = " << kResultFormat << "\n";
  o << "# ok = " << (r.ok ? 1 : 0) << "\n";
  std::string err = r.error;
  std::replace(err.begin(), err.end(), '\n', ' ');
  o << "# error = " << err << "\n";
  o << "# kind = " << (r.kind == SimKind::Shear ? "shear" : "iso") << "\n";
  o << "# e_iso = " << r.e_iso << "\n# p_iso_kPa = " << r.p_iso_kPa << "\n# inertial_number = " << r.inertial_number
    << "\n# n_particles = " << r.n_particles << "\n# steps = " << r.steps << "\n# seconds = " << r.seconds << "\n";
  o << (r.kind == SimKind::Shear ? "eps1_pct,q_over_sigma3,epsv_pct\n" : "p_kPa,void_ratio,epsv_pct\n");
  for (std::size_t i = 0; i < r.x.size(); ++i) o << r.x[i] << "," << r.y1[i] << "," << r.y2[i] << "\n";
  // the last line: an entry without it (or with another count) was cut short and is not a result
  o << "# end = " << r.x.size() << "\n";
  write_file_atomic(path, o.str());  // .tmp, fsync, rename: the name only ever holds a whole entry
}

std::optional<SimResult> read_cached_result(const std::string& path, std::string* why) {
  auto reject = [&](const std::string& w) -> std::optional<SimResult> {
    if (why) *why = w;
    return std::nullopt;
  };
  std::ifstream in(path);
  if (!in) return reject("cannot be read");
  SimResult r;
  std::string line;
  bool header_done = false, have_ok = false, have_kind = false;
  long format = 1, end_rows = -1;
  try {
    while (std::getline(in, line)) {
      if (end_rows >= 0) {
        if (!line.empty()) return reject("text after its end line");
        continue;
      }
      if (line.rfind("# ", 0) == 0) {
        const auto eq = line.find(" = ");
        if (eq == std::string::npos) continue;
        const std::string k = line.substr(2, eq - 2), v = line.substr(eq + 3);
        if (k == "format") format = std::stol(v);
        else if (k == "ok") { r.ok = v == "1"; have_ok = true; }
        else if (k == "error") r.error = v;
        else if (k == "kind") { r.kind = v == "shear" ? SimKind::Shear : SimKind::Iso; have_kind = true; }
        else if (k == "e_iso") r.e_iso = std::stod(v);
        else if (k == "p_iso_kPa") r.p_iso_kPa = std::stod(v);
        else if (k == "inertial_number") r.inertial_number = std::stod(v);
        else if (k == "n_particles") r.n_particles = std::stol(v);
        else if (k == "steps") r.steps = std::stol(v);
        else if (k == "seconds") r.seconds = std::stod(v);
        else if (k == "end") end_rows = std::stol(v);
        continue;
      }
      if (!header_done) {
        header_done = true;
        continue;
      }
      if (line.empty()) continue;
      double a, b, c;
      char tail = 0;
      if (std::sscanf(line.c_str(), "%lf,%lf,%lf%c", &a, &b, &c, &tail) != 3) return reject("a cut or malformed row");
      r.x.push_back(a);
      r.y1.push_back(b);
      r.y2.push_back(c);
    }
  } catch (const std::exception&) {
    return reject("a malformed header value");
  }
  if (!have_ok || !have_kind) return reject("no ok/kind header (cut short)");
  if (format >= 2 && end_rows < 0) return reject("no end line (cut short)");
  if (end_rows >= 0 && end_rows != static_cast<long>(r.x.size()))
    return reject("its end line counts " + std::to_string(end_rows) + " rows, it holds " + std::to_string(r.x.size()));
  return r;
}

SimResult read_result_file(const std::string& path) {
  std::string why;
  std::optional<SimResult> r = read_cached_result(path, &why);
  if (!r) throw InputError("cache file " + path + ": " + why);
  return *r;
}

SimRunner::SimRunner(const Comm& world, int ranks_per_sim, std::string cache_dir, bool verbose)
    : world_(world), cache_(std::move(cache_dir)), verbose_(verbose) {
  const int rps = std::max(1, std::min(ranks_per_sim, world_.size()));
  n_groups_ = std::max(1, world_.size() / rps);
  color_ = std::min(world_.rank() / rps, n_groups_ - 1);
  group_ = world_.split(color_, world_.rank());
  install_halt_signal_handlers();  // a signal between two simulations must not kill a rank mid-write
  std::string err;
  if (world_.is_master()) {
    try {
      fs::create_directories(cache_ + "/runs");
      fs::create_directories(cache_ + "/rearranged");
      fs::create_directories(cache_ + "/tmp");
    } catch (const std::exception& e) {
      err = "cannot create the simulation cache '" + cache_ + "': " + e.what();
    }
  }
  world_.bcast_string(err);
  if (!err.empty()) throw InputError(err);
}

std::string SimRunner::rearranged_sample(const Config& cfg) {
  Config rc = rearrangement_config(cfg);
  const std::string key = hash_hex("epoch=" + std::to_string(kCacheEpoch) + "\n" + key_toml(rc));
  const std::string path = cache_ + "/rearranged/" + key + ".h5";
  int have = 0;
  if (group_.is_master()) {
    have = fs::exists(path) ? 1 : 0;
    if (have && !checked_samples_.count(path)) {
      // a sample on disk is a result only when it reads whole with its checksums
      try {
        (void)read_checkpoint(path);
        checked_samples_.insert(path);
      } catch (const std::exception& e) {
        std::printf("[calib] cached rearranged sample %s cannot be used (%s): removed, it is made again\n",
                    path.c_str(), e.what());
        std::fflush(stdout);
        std::error_code ec;
        fs::remove(path, ec);
        have = 0;
      }
    }
  }
  group_.bcast(&have, sizeof have);
  if (have) return path;
  const std::string dir = cache_ + "/tmp/rearr_" + key + "_" + std::to_string(color_);
  quiet_settings(rc, dir);
  RunOptions opt;
  opt.quiet = true;
  opt.overwrite = true;
  opt.stop_after = "rearrange";
  opt.checkpoint_at_stop = true;
  const double t0 = now_s();
  TriaxialTest t(group_, rc, opt);
  if (t.run() == kExitHalted) throw Interrupted("interrupted by signal " + std::to_string(pending_signal()));  // group-collective
  std::string err;
  if (group_.is_master()) {
    try {
      fs::rename(t.last_checkpoint(), path + ".tmp");
      commit_file(path + ".tmp", path);
      checked_samples_.insert(path);
      fs::remove_all(dir);
      if (verbose_) {
        std::printf("[calib] rearranged sample %s (seed %ld, scale %g, RC %g %%) cached in %.0f s\n", key.c_str(),
                    rc.get_int("sample.seed"), rc.get_real("sample.scale"), rc.get_real("sample.rubber_content_pct"),
                    now_s() - t0);
        std::fflush(stdout);
      }
    } catch (const std::exception& e) {
      err = std::string("caching the rearranged sample: ") + e.what();
    }
  }
  group_.bcast_string(err);
  if (!err.empty()) throw InputError(err);
  return path;
}

bool SimRunner::group_stop() {
  int stop = group_.is_master() && pending_signal() != 0 ? 1 : 0;
  group_.bcast(&stop, sizeof stop);
  return stop != 0;
}

SimResult SimRunner::run_one(const SimRequest& r, const std::string& key) {
  SimResult res;
  res.kind = r.kind;
  res.key = key;
  const double t0 = now_s();
  const std::string dir = cache_ + "/tmp/" + key + "_" + std::to_string(color_);
  try {
    Config cfg = r.cfg;
    quiet_settings(cfg, dir);
    const std::string ckpt = rearranged_sample(cfg);
    RunOptions opt;
    opt.quiet = true;
    opt.overwrite = true;
    opt.restart = ckpt;
    opt.restart_new_parameters = true;
    if (r.kind == SimKind::Iso) opt.stop_after = "isotropic";
    TriaxialTest t(group_, cfg, opt);
    if (t.run() == kExitHalted) throw Interrupted("interrupted by signal " + std::to_string(pending_signal()));  // the group halts together
    const double sigma0 = cfg.get_real("isotropic.sigma0_kPa");
    if (group_.is_master()) {
      const TimeSeries& s = t.series();
      const auto& st = s.column("stage");
      const auto& e1 = s.column("eps1");
      const auto& ev = s.column("epsv");
      const auto& q = s.column("q");
      const auto& p = s.column("p");
      const auto& vr = s.column("void_ratio");
      const auto& I = s.column("inertial_number");
      // end of the isotropic stage: the last stage-3 row
      long last3 = -1;
      for (std::size_t i = 0; i < st.size(); ++i)
        if (st[i] == 3) last3 = static_cast<long>(i);
      if (last3 < 0) throw NumericalError("no isotropic-compression row in the time series");
      res.e_iso = vr[last3];
      res.p_iso_kPa = p[last3] / 1e3;
      if (r.kind == SimKind::Shear) {
        double Isum = 0;
        long nI = 0;
        for (std::size_t i = 0; i < st.size(); ++i) {
          if (st[i] != 4) continue;
          res.x.push_back(100.0 * e1[i]);
          res.y1.push_back(q[i] / (sigma0 * 1e3));
          res.y2.push_back(100.0 * ev[i]);
          Isum += I[i];
          ++nI;
        }
        res.inertial_number = nI ? Isum / nI : 0;
      }
    }
    if (r.kind == SimKind::Iso && !r.p_levels_kPa.empty()) {
      // isotropic loading with the shearing (Table 2) friction, level by level (docs/physics.md §5.3 servo)
      Simulation& sim = t.simulation();
      sim.set_observer([](Simulation&) {});
      sim.set_contact_table(ContactTable::from_config(cfg));
      sim.set_wall_params(wall_params_from_config(cfg));
      double Vs = 0;
      if (group_.is_master()) {
        const double n = t.series().column("porosity").back();
        Vs = (1.0 - n) * sim.walls().box().volume();
        res.x.push_back(res.p_iso_kPa);
        res.y1.push_back(res.e_iso);
        res.y2.push_back(0.0);
      }
      Cadence cad;
      cad.check_every = 100;
      cad.output_every = 1000000000L;
      for (double pk : r.p_levels_kPa) {
        IsotropicStage stage(sim.step_count(), sim.walls(), pk * 1e3, cfg.get_real("isotropic.stress_tol"),
                             cfg.get_real("isotropic.unbalanced_tol"), cfg.get_int("isotropic.max_steps"),
                             cfg.get_real("servo.alpha"), cfg.get_real("servo.v_max"),
                             cfg.get_real("servo.integral_steps"), cad);
        StepFlags f;
        f.measure = true;
        sim.set_flags(f);
        if (!sim.run(stage, cfg.get_int("isotropic.max_steps") + 10))
          throw NumericalError("isotropic load step to " + std::to_string(pk) + " kPa did not converge");
        if (group_.is_master()) {
          const WallStress ws = WallStress::of(sim.last_sync(), sim.walls());
          const double e = sim.walls().box().volume() / Vs - 1.0;
          res.x.push_back(ws.sigma.mean() / 1e3);
          res.y1.push_back(e);
          res.y2.push_back(100.0 * (res.e_iso - e) / (1.0 + res.e_iso));
        }
      }
    }
    res.steps = t.simulation().step_count();
    // the group master holds the curves and writes them; the other ranks read the file
    res.n_particles = group_.sum(static_cast<long>(t.simulation().particles().n_owned()));
    res.ok = true;
    for (double v : res.y1)
      if (!std::isfinite(v)) {
        res.ok = false;
        res.error = "non-finite result";
      }
  } catch (const Interrupted& e) {
    res.ok = false;
    res.interrupted = true;
    res.error = e.what();
  } catch (const StorageError& e) {
    res.ok = false;
    res.storage_full = true;  // the storage failed, not the simulation: never cached
    res.error = e.what();
  } catch (const std::exception& e) {
    res.ok = false;
    res.error = e.what();
  }
  res.seconds = now_s() - t0;
  if (group_.is_master()) {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  return res;
}

std::vector<SimResult> SimRunner::run(const std::vector<SimRequest>& reqs) {
  const std::size_t n = reqs.size();
  std::vector<std::string> keys(n);
  for (std::size_t i = 0; i < n; ++i) keys[i] = request_key(reqs[i]);
  auto path_of = [&](std::size_t i) { return cache_ + "/runs/" + keys[i] + ".csv"; };
  std::vector<char> have(n, 0);
  if (world_.is_master())
    for (std::size_t i = 0; i < n; ++i) {
      if (!fs::exists(path_of(i))) continue;
      // an entry that does not read whole is absent: the simulation runs again
      std::string why;
      if (read_cached_result(path_of(i), &why)) {
        have[i] = 1;
        continue;
      }
      std::error_code ec;
      fs::remove(path_of(i), ec);
      std::printf("[calib] cache entry %s is incomplete or corrupt (%s): removed, the simulation runs again\n",
                  path_of(i).c_str(), why.c_str());
      std::fflush(stdout);
    }
  world_.bcast_vector(have);
  // distinct missing requests (the same request may appear twice in a batch)
  std::vector<std::size_t> todo;
  for (std::size_t i = 0; i < n; ++i) {
    if (have[i]) continue;
    bool dup = false;
    for (std::size_t j : todo) dup |= keys[j] == keys[i];
    if (!dup) todo.push_back(i);
  }
  const double t0 = now_s();
  if (world_.is_master() && verbose_ && !todo.empty()) {
    std::printf("[calib] %zu simulation(s): %zu cached, running %zu on %d group(s)\n", n, n - todo.size(), todo.size(),
                n_groups_);
    std::fflush(stdout);
  }
  // rearranged samples first (one per distinct rearrangement config), spread over the groups
  {
    std::vector<std::string> rkeys;
    std::vector<std::size_t> rfirst;
    for (std::size_t i : todo) {
      const std::string k = rearrangement_config(reqs[i].cfg).to_toml();
      if (std::find(rkeys.begin(), rkeys.end(), k) == rkeys.end()) {
        rkeys.push_back(k);
        rfirst.push_back(i);
      }
    }
    bool stop = false;
    for (std::size_t a = 0; a < rfirst.size() && !stop; ++a) {
      if (static_cast<int>(a % n_groups_) != color_) continue;
      if ((stop = group_stop())) break;
      try {
        rearranged_sample(reqs[rfirst[a]].cfg);
      } catch (const Interrupted&) {
        stop = true;
      }
    }
    if (world_.sum(stop ? 1L : 0L) > 0)
      throw Interrupted("interrupted by a signal while preparing samples; finished simulations are cached: run the same command again to continue");
  }
  // longest first (particles x strain as the cost), dealt to the least-loaded group
  std::vector<double> cost(todo.size());
  for (std::size_t a = 0; a < todo.size(); ++a) {
    const Config& c = reqs[todo[a]].cfg;
    const double s = c.get_real("sample.scale");
    cost[a] = s * s * s * (reqs[todo[a]].kind == SimKind::Shear ? 1.0 + c.get_real("shear.eps1_end_pct") / 5.0 : 1.0);
  }
  std::vector<std::size_t> order(todo.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return cost[a] > cost[b]; });
  std::vector<double> load(n_groups_, 0.0);
  std::vector<int> owner(todo.size(), 0);
  for (std::size_t a : order) {
    const int g = static_cast<int>(std::min_element(load.begin(), load.end()) - load.begin());
    owner[a] = g;
    load[g] += cost[a];
  }
  bool stop = false;
  long n_done = 0;
  std::string storage_error;
  for (std::size_t a : order) {
    if (owner[a] != color_) continue;
    if ((stop = group_stop())) break;
    const std::size_t i = todo[a];
    SimResult r = run_one(reqs[i], keys[i]);
    if (r.storage_full) storage_error = r.error;
    if ((stop = r.interrupted || r.storage_full)) break;  // not cached: the same command runs it again
    ++n_done;
    if (group_.is_master()) {
      write_result_file(path_of(i), r);
      if (verbose_) {
        if (r.ok)
          std::printf("[calib]   %-28s done in %5.0f s (%ld particles, e_iso %.4f)\n", reqs[i].label.c_str(), r.seconds,
                      r.n_particles, r.e_iso);
        else
          std::printf("[calib]   %-28s FAILED after %.0f s: %s\n", reqs[i].label.c_str(), r.seconds, r.error.c_str());
        std::fflush(stdout);
      }
    }
  }
  if (world_.sum(storage_error.empty() ? 0L : 1L) > 0) {
    if (!storage_error.empty()) std::fprintf(stderr, "[calib] %s\n", storage_error.c_str());
    throw StorageError("the storage of the simulation cache '" + cache_ +
                       "' is full; the finished simulations are cached: make room and run the same command again");
  }
  if (const long n_stop = world_.sum(stop ? 1L : 0L); n_stop > 0) {
    const long done = world_.sum(group_.is_master() ? n_done : 0L);
    throw Interrupted("interrupted by a signal: " + std::to_string(done) + " of this batch's " +
                      std::to_string(todo.size()) + " simulation(s) finished and are cached with the earlier ones; "
                      "run the same command again to continue");
  }
  std::vector<SimResult> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    out[i] = read_result_file(path_of(i));
    out[i].key = keys[i];
    out[i].cached = have[i] != 0;
  }
  // bookkeeping (the same on every rank)
  n_cached_ += static_cast<long>(n - todo.size());
  n_run_ += static_cast<long>(todo.size());
  for (std::size_t a = 0; a < todo.size(); ++a) sim_seconds_ += out[todo[a]].seconds;
  if (world_.is_master() && verbose_ && !todo.empty()) {
    std::printf("[calib] batch done in %.0f s\n", now_s() - t0);
    std::fflush(stdout);
  }
  return out;
}

}  // namespace dem::calib
