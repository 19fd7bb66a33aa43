#pragma once
// The closed loop's evaluator (internal to src/calib/): Core turns (test, model, seed) into solver
// requests, runs them in batches through the SimRunner, measures density tables and gives every
// evaluation's residuals. Used by the loop (closed_loop.cpp), --identify, the synthesizer and the
// prediction from a report (predict.cpp).
#include "loop_types.hpp"

namespace dem::calib::loop {

/// Shared machinery of the loop and the synthesizer.
class Core {
 public:
  Core(const Comm& world, CalibConfig cc, bool verbose) : world_(world), cc_(std::move(cc)), verbose_(verbose) {
    if (cc_.ranks_per_sim > world.size())
      throw InputError("run.ranks_per_sim = " + std::to_string(cc_.ranks_per_sim) + " needs " +
                       std::to_string(cc_.ranks_per_sim) + " MPI ranks for one simulation; this job has " +
                       std::to_string(world.size()) + " (start it with mpirun -n " + std::to_string(cc_.ranks_per_sim) +
                       " or more, or lower run.ranks_per_sim)");
    base_ = cc_.base_solver_config();
  }

  void log(const std::string& s) const {
    if (world_.is_master() && verbose_) {
      std::printf("[calib] %s\n", s.c_str());
      std::fflush(stdout);
    }
  }

  /// The solver config of one simulation of test t at model m and seed.
  SimRequest request(const TestInfo& t, const Model& m, long seed, const std::string& tag) const {
    SimRequest r;
    Config c = base_;
    c.set("sample.seed", seed);
    c.set("sample.rubber_content_pct", t.lab->rubber_pct);
    const double mu = t.mu_prep;
    c.set("isotropic.mu_ss", mu);
    c.set("isotropic.mu_rs", mu);
    for (const char* k : {"isotropic.mu_r_ss", "isotropic.mu_r_rs", "isotropic.mu_r_rr"}) c.set(k, cc_.mu_r_prep);
    if (t.target.shear) {
      r.kind = SimKind::Shear;
      c.set("isotropic.sigma0_kPa", t.lab->sigma3_kPa);
      c.set("shear.b", t.lab->b);
      c.set("shear.eps1_end_pct", t.target.grid.back() + 0.05);
    } else {
      r.kind = SimKind::Iso;
      c.set("isotropic.sigma0_kPa", t.target.grid.front());
      r.p_levels_kPa.assign(t.target.grid.begin() + 1, t.target.grid.end());
    }
    c.set("shear.snapshot_strains_pct", std::vector<double>{});
    if (t.rate_factor != 1.0) c.set("shear.inertial_number", base_.get_real("shear.inertial_number") * t.rate_factor);
    if (t.lab->h_over_d) c.set("sample.box_mm", box_for(*t.lab->h_over_d));
    for (std::size_t i = 0; i < m.keys.size(); ++i) c.set(m.keys[i], m.x[i]);
    if (m.effect) m.effect->apply(c, m.ev, ectx_);
    c.validate();
    r.cfg = c;
    r.label = t.lab->id + " s" + std::to_string(seed) + (tag.empty() ? "" : " " + tag);
    return r;
  }

  /// The preparation friction that reaches test t's relative density in `tables` (state_map.hpp);
  /// `clamped` says whether the target lay outside the table's range.
  static double mu_prep_for(const std::map<TableKey, DensityTable>& tables, const TestInfo& t, bool& clamped) {
    return tables.at(t.table_key()).mu_for(t.Dr_lab, clamped);
  }

  /// The DEM box of a specimen of slenderness H/D (state_map.hpp).
  std::vector<double> box_for(double hd) const { return box_for_slenderness(base_.get_list("sample.box_mm"), hd); }

  /// Rate mapping (state_map.hpp rate_factors): every shear test with a strain rate shears at
  /// shear.inertial_number x rate / rate_ref. Sets each test's rate_factor; returns notes for the report.
  std::vector<std::string> map_rates(std::vector<TestInfo>& tests) const {
    std::vector<std::optional<double>> rates;
    for (const auto& t : tests) rates.push_back(t.target.shear ? t.lab->strain_rate_pct_per_min : std::nullopt);
    const std::vector<double> f = rate_factors(rates, cc_.rate_ref_pct_per_min);
    const double ref = rate_reference(rates, cc_.rate_ref_pct_per_min);
    std::vector<std::string> notes;
    if (!(ref > 0)) return notes;  // no test gives a rate: every test at shear.inertial_number
    const double I0 = base_.get_real("shear.inertial_number");
    for (std::size_t i = 0; i < tests.size(); ++i) {
      TestInfo& t = tests[i];
      t.rate_factor = f[i];
      if (t.target.shear && !rates[i])
        notes.push_back("test " + t.lab->id + ": no strain rate; sheared at the reference rate " + num(ref) + " %/min");
      if (!(I0 * f[i] <= 0.1))
        throw InputError("test " + t.lab->id + ": strain rate " + num(*rates[i]) + " %/min maps to inertial number " +
                         num(I0 * f[i]) + " (> 0.1, not quasi-static); lower solver shear.inertial_number or raise "
                         "mapping.rate_ref_pct_per_min");
    }
    notes.push_back("rate mapping: shear.inertial_number " + num(I0) + " at " + num(ref) +
                    " %/min; each test at inertial number x (its rate / " + num(ref) + " %/min)");
    return notes;
  }

  /// The loop's view of lab test `lt`: its target curve and relative density; none for a test the
  /// solver cannot prepare (all rubber). Notes for the report go to `notes`.
  std::optional<TestInfo> test_info(const LabTest& lt, const Dataset& ds, std::vector<std::string>& notes) const {
    if (lt.rubber_pct >= 99.5) {
      notes.push_back("test " + lt.id + " skipped: " + num(lt.rubber_pct) +
                      " % rubber by mass; the sample generator needs some sand (sample.rubber_content_pct < 100)");
      return std::nullopt;
    }
    TestInfo ti;
    ti.lab = &lt;
    ti.target = make_target(lt, cc_);
    if (auto dr = ds.relative_density_pct(lt)) {
      ti.Dr_lab = *dr;
    } else {
      ti.Dr_lab = cc_.default_Dr_pct;
      ti.Dr_default = true;
      notes.push_back("test " + lt.id + ": no Dr0_pct and no e_max/e_min; mapped at mapping.default_Dr_pct = " +
                      num(cc_.default_Dr_pct) + " %");
    }
    if (lt.type == TestType::TE)
      notes.push_back("test " + lt.id + " (TE): run as constant b = 1 (sigma2 = sigma1, the extension stress state) "
                      "with compression of the x platens");
    if (lt.h_over_d) {
      const std::vector<double> bx = box_for(*lt.h_over_d);
      notes.push_back("test " + lt.id + ": H/D " + num(*lt.h_over_d, 3) + " -> DEM box " + num(bx[0], 4) + " x " +
                      num(bx[1], 4) + " x " + num(bx[2], 4) + " mm (before sample.scale), its own density table");
    }
    return ti;
  }

  /// A preparation-only request (density table).
  SimRequest prep_request(const TableKey& key, double mu, long seed, const Model& m) const {
    TestInfo t;
    LabTest dummy;  // request() reads it and keeps nothing of it
    dummy.id = "prep";
    dummy.rubber_pct = key.rc;
    dummy.sigma3_kPa = key.sigma;
    if (key.hd > 0) dummy.h_over_d = key.hd;
    dummy.type = TestType::ISO;
    t.lab = &dummy;
    t.target.shear = false;
    t.target.grid = {key.sigma};
    t.mu_prep = mu;
    SimRequest r = request(t, m, seed, "");
    r.p_levels_kPa.clear();
    r.label = "prep RC " + num(key.rc, 3) + (key.hd > 0 ? " H/D " + num(key.hd, 3) : "") + " mu " + num(mu, 3) +
              " s" + std::to_string(seed);
    return r;
  }

  /// The preparation runs of the density tables of `keys` at model m (density_tables measures them).
  std::vector<SimRequest> table_requests(const std::set<TableKey>& keys, const Model& m) const {
    std::vector<SimRequest> rq;
    for (const auto& key : keys)
      for (double mu : cc_.mu_prep)
        for (long s : cc_.mapping_seeds) rq.push_back(prep_request(key, mu, s, m));
    return rq;
  }
  /// The tables of `keys` from the results of table_requests(keys, .), which start at res[k0].
  std::map<TableKey, DensityTable> tables_from(const std::set<TableKey>& keys, const std::vector<SimRequest>& rq,
                                               const std::vector<SimResult>& res, std::size_t k0) const {
    std::map<TableKey, DensityTable> out;
    std::size_t k = k0;
    for (const auto& key : keys) {
      std::vector<double> e;
      for (std::size_t i = 0; i < cc_.mu_prep.size(); ++i) {
        double s = 0;
        int n = 0;
        for (std::size_t j = 0; j < cc_.mapping_seeds.size(); ++j, ++k) {
          if (!res[k].ok) throw NumericalError("density mapping run failed (" + rq[k].label + "): " + res[k].error);
          s += res[k].e_iso;
          ++n;
        }
        e.push_back(s / n);
      }
      out[key] = DensityTable::from_measurements(key.rc, key.sigma, cc_.mu_prep, e);
    }
    return out;
  }

  /// Measure the density tables, one per (rubber content, preparation stress): each test is prepared
  /// to its relative density AT ITS OWN confining stress. Collective.
  std::map<TableKey, DensityTable> density_tables(SimRunner& run, const std::set<TableKey>& keys, const Model& m) const {
    const std::vector<SimRequest> rq = table_requests(keys, m);
    log("density mapping: " + std::to_string(rq.size()) + " preparation runs (" + std::to_string(keys.size()) +
        " rubber content x stress (x H/D) set(s))");
    return tables_from(keys, rq, run.run(rq), 0);
  }

  /// The density tables a model with a state effect prepared with, by Model::json (state_preparations).
  struct StateTables {
    std::map<TableKey, DensityTable> tables;
    std::vector<std::string> clamped;  ///< tests whose relative density lies outside the tables' range
  };
  /// Models with a STATE effect (effects.hpp) prepare each test with density tables measured at
  /// their own point, effect on: the effect changes the DEM void-ratio range itself, so tables of
  /// another point would prepare the wrong state. One batch of preparation runs for every such model
  /// of `models` (repeats are answered by the cache); returns the models with Model::mu_prep set.
  /// Collective.
  std::vector<Model> state_preparations(SimRunner& run, const std::vector<TestInfo>& tests,
                                        const std::vector<Model>& models, const std::vector<int>& which) const {
    std::vector<Model> out = models;
    std::set<TableKey> keys;
    for (int t : which) keys.insert(tests[t].table_key());
    std::vector<SimRequest> rq;
    std::vector<std::size_t> state, first;
    for (std::size_t mi = 0; mi < models.size(); ++mi) {
      if (!models[mi].effect || models[mi].effect->kind != EffectKind::State) continue;
      Model bare = models[mi];
      bare.mu_prep.reset();
      state.push_back(mi);
      first.push_back(rq.size());
      for (auto& r : table_requests(keys, bare)) rq.push_back(std::move(r));
    }
    if (state.empty()) return out;
    const std::vector<SimResult> res = run.run(rq);
    for (std::size_t k = 0; k < state.size(); ++k) {
      Model& m = out[state[k]];
      StateTables st;
      st.tables = tables_from(keys, rq, res, first[k]);
      auto mu = std::make_shared<std::vector<double>>();
      for (std::size_t t = 0; t < tests.size(); ++t) {
        if (!st.tables.count(tests[t].table_key())) {
          mu->push_back(tests[t].mu_prep);
          continue;
        }
        bool clamped = false;
        mu->push_back(mu_prep_for(st.tables, tests[t], clamped));
        if (clamped) st.clamped.push_back(tests[t].lab->id);
      }
      m.mu_prep = mu;
      Model key = m;
      key.mu_prep.reset();
      StateTables& all = state_tables_[key.json().dump()];  // tables of other test sets are kept
      for (auto& [k, tb] : st.tables) all.tables[k] = tb;
      for (auto& id : st.clamped)
        if (std::find(all.clamped.begin(), all.clamped.end(), id) == all.clamped.end()) all.clamped.push_back(id);
    }
    return out;
  }
  /// The tables state_preparations measured for model m (empty when it has none).
  StateTables state_tables_of(const Model& m) const {
    auto it = state_tables_.find(m.json().dump());
    return it == state_tables_.end() ? StateTables{} : it->second;
  }

  /// Evaluate several models on a set of tests and seeds in ONE batch. Collective.
  std::vector<Eval> evaluate(SimRunner& run, const std::vector<TestInfo>& tests, const std::vector<Model>& models_in,
                             const std::vector<int>& which, const std::vector<long>& seeds, const std::string& tag) const {
    const std::vector<Model> models = state_preparations(run, tests, models_in, which);
    std::vector<SimRequest> rq;
    for (std::size_t mi = 0; mi < models.size(); ++mi)
      for (int t : which) {
        TestInfo ti = tests[t];
        if (models[mi].mu_prep) ti.mu_prep = models[mi].mu_prep->at(static_cast<std::size_t>(t));
        for (long s : seeds) rq.push_back(request(ti, models[mi], s, tag + (models.size() > 1 ? "#" + std::to_string(mi) : "")));
      }
    std::vector<SimResult> res = run.run(rq);
    std::vector<Eval> out(models.size());
    std::size_t k = 0;
    for (std::size_t mi = 0; mi < models.size(); ++mi) {
      Eval& ev = out[mi];
      ev.tests = which;
      ev.store.assign(res.begin() + static_cast<long>(k), res.begin() + static_cast<long>(k + which.size() * seeds.size()));
      k += which.size() * seeds.size();
      ev.n_seeds = seeds.size();
      ev.per_seed.assign(seeds.size(), {});
      for (std::size_t ti = 0; ti < which.size(); ++ti) {
        std::vector<const SimResult*> ptr;
        for (std::size_t si = 0; si < seeds.size(); ++si) ptr.push_back(&ev.sim(ti, si));
        ev.mean.push_back(residual(tests[which[ti]].target, ptr, scales_, cc_));
        for (std::size_t si = 0; si < seeds.size(); ++si)
          ev.per_seed[si].push_back(residual(tests[which[ti]].target, {ptr[si]}, scales_, cc_));
      }
      ev.J = objective(ev.mean);
    }
    return out;
  }

  const Comm& world_;
  CalibConfig cc_;
  bool verbose_;
  Config base_;
  EffectContext ectx_;
  Scales scales_;
  mutable std::map<std::string, StateTables> state_tables_;  ///< state_preparations' tables by Model::json
};

}  // namespace dem::calib::loop
