// dem_calibrate --predict (closed_loop.hpp): a calibrated model, read back from its report, run on
// another dataset. Every test is predicted; the normalisation scales, the effect context, the
// protocol and the density mapping are the report's, so the errors read like the report's
// held-out errors.
#include <cmath>
#include <cstdlib>
#include <fstream>

#include "dem/calib/closed_loop.hpp"
#include "loop_core.hpp"
#include "loop_files.hpp"

namespace dem::calib {

namespace {

using namespace loop;

Json read_report(const std::string& dir) {
  const std::string path = dir + "/report.json";
  std::ifstream f(path);
  if (!f) throw InputError("--predict: no report at '" + path + "' (give a dem_calibrate --out folder)");
  try {
    Json j = Json::parse(f);
    if (!j.is_object() || j.value("tool", std::string()) != "dem_calibrate")
      throw InputError("--predict: '" + path + "' is not a dem_calibrate calibration report");
    return j;
  } catch (const Json::exception& e) {
    throw InputError("--predict: '" + path + "' is not valid JSON: " + e.what());
  }
}

/// The report's code must be this one's (project version and simulation epoch), else its model would
/// not give the simulations it was calibrated with.
void check_code(const Json& rep, const std::string& path) {
  if (!rep.contains("code"))
    throw InputError("--predict: " + path + " records no code version (made before reports carried one); "
                     "calibrate again with this version (" + std::string(code_version_string()) + ")");
  const Json& c = rep.at("code");
  const std::string pv = c.value("project_version", std::string("?"));
  const int ep = c.value("simulation_epoch", -1);
  if (pv != project_version() || ep != kCacheEpoch)
    throw InputError("--predict: " + path + " was made by code version " + c.value("version", pv) +
                     " (simulation epoch " + std::to_string(ep) + "); this is " + code_version_string() +
                     " (simulation epoch " + std::to_string(kCacheEpoch) +
                     "): the same parameters would not give the same simulations; calibrate again with this version");
}

class Predictor : public Core {
 public:
  Predictor(const Comm& world, const PredictOptions& o, const Json& rep, CalibConfig cc)
      : Core(world, std::move(cc), o.verbose), o_(o), rep_(rep) {
    const Config& b = base_;
    ds_ = read_dataset(o_.data, o_.manifest, DensityPair{b.get_real("sample.density_sand"), b.get_real("sample.density_rubber")});
    for (const auto& lt : ds_.tests) {
      std::optional<TestInfo> ti = test_info(lt, ds_, notes_);
      if (!ti) continue;
      ti->val = true;
      tests_.push_back(*ti);
    }
    if (tests_.empty()) throw InputError("--predict: no usable test in " + ds_.folder);
    for (auto& n : map_rates(tests_)) notes_.push_back(n);
    for (const auto& n : ds_.notes) notes_.push_back(n);
    const Json& sc = rep.at("scales");
    scales_.q = sc.at("q_over_sigma3").get<double>();
    scales_.v = sc.at("epsv_pct").get<double>();
    scales_.e = sc.at("iso_epsv_pct").get<double>();
    if (!rep.contains("effect_context")) throw InputError("--predict: the report records no effect_context");
    const Json& ec = rep.at("effect_context");
    ectx_.sigma_ref_kPa = ec.at("sigma_ref_kPa").get<double>();
    ectx_.has_rubber = ec.at("has_rubber").get<bool>();
    ectx_.has_shear = ec.at("has_shear").get<bool>();
    const Json& pm = rep.at("parameters");
    const bool has_final = pm.contains("final");
    which_ = has_final ? "final" : "base";
    model_ = model_from_json(pm.at(which_), base_, "--predict: parameters." + which_);
    if (!rep.contains("mapping_model")) throw InputError("--predict: the report records no mapping_model");
    mapping_ = model_from_json(rep.at("mapping_model"), base_, "--predict: mapping_model");
    // index properties the calibration data had and this dataset gives otherwise (or not at all)
    const Json idx = rep.at("dataset").value("index_properties", Json::object());
    for (auto it = idx.begin(); it != idx.end(); ++it) {
      const double v = it.value().get<double>();
      const auto mine = ds_.index_value(it.key());
      if (!mine)
        warnings_.push_back("index property " + it.key() + " = " + num(v) + " of the calibration data is not given here");
      else if (std::fabs(*mine - v) > 1e-9 * std::max(1.0, std::fabs(v)))
        warnings_.push_back("index property " + it.key() + " differs: " + num(*mine) + " here, " + num(v) +
                            " in the calibration data");
    }
    for (const auto& [k, v] : ds_.index)
      if (!idx.contains(k)) warnings_.push_back("index property " + k + " = " + num(v) + " is not in the calibration data");
  }

  int run();

 private:
  PredictOptions o_;
  Json rep_;
  Dataset ds_;
  std::vector<TestInfo> tests_;
  std::vector<std::string> notes_, warnings_;
  std::string which_;
  Model model_, mapping_;  ///< the model, and the point its density tables are measured at
};

int Predictor::run() {
  const double t0 = now_s();
  const CalibConfig& c = cc_;
  open_output_folder(world_, o_.out, o_.overwrite);
  for (const auto& w : warnings_) log("warning: " + w);
  SimRunner run(world_, c.ranks_per_sim, c.resolved_cache_dir(), verbose_);
  std::vector<int> all(tests_.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  std::set<TableKey> tkeys;
  for (const auto& t : tests_) tkeys.insert(t.table_key());
  // the loop's mapping: tables measured at the report's mapping_model (the start parameters, the
  // calibrated point with mapping.remap, the winner's own with mapping.remap_effects); a state
  // effect measures its own at the model's point (Core::state_preparations)
  std::map<TableKey, DensityTable> tables;
  std::vector<std::string> clamped;
  const bool state = model_.effect && model_.effect->kind == EffectKind::State;
  Model m = model_;
  if (!state) {
    tables = density_tables(run, tkeys, mapping_);
    auto mu = std::make_shared<std::vector<double>>();
    for (auto& t : tests_) {
      t.mu_prep = mu_prep_for(tables, t, t.clamped);
      mu->push_back(t.mu_prep);
      if (t.clamped) clamped.push_back(t.lab->id);
    }
    m.mu_prep = mu;
  }
  const std::vector<Eval> ev = evaluate(run, tests_, {m}, all, c.seeds, "predict");
  if (state) {
    const StateTables st = state_tables_of(m);
    tables = st.tables;
    clamped = st.clamped;
  }
  if (world_.is_master()) {
    Json out = Json::object();
    out["tool"] = "dem_calibrate --predict";
    out["command"] = o_.command_line;
    out["code"] = code_json();
    Json src = Json::object();
    src["report"] = o_.report;
    src["command"] = rep_.value("command", std::string());
    src["code"] = rep_.at("code");
    src["dataset"] = rep_.at("dataset");
    src["model"] = which_;
    out["calibration_report"] = src;
    out["dataset"] = dataset_json(ds_, notes_);
    out["warnings"] = warnings_;
    out["calibration_config_toml"] = rep_.at("calibration_config_toml");
    out["scales"] = rep_.at("scales");
    out["effect_context"] = rep_.at("effect_context");
    Json params = Json::object();
    params["final"] = model_.json();
    out["parameters"] = params;
    out["density_tables"] = tables_json(tables);
    out["outside_dem_range"] = clamped;
    Json tj = Json::array();
    for (std::size_t i = 0; i < tests_.size(); ++i) {
      const TestInfo& t = tests_[i];
      const SimResult& s = ev[0].sim(i, 0);
      Json x = Json::object();
      x["test_id"] = t.lab->id;
      x["type"] = to_string(t.lab->type);
      x["set"] = "prediction";
      x["sigma3_kPa"] = t.lab->sigma3_kPa;
      x["rubber_pct"] = t.lab->rubber_pct;
      x["Dr_lab_pct"] = t.Dr_lab;
      x["mu_prep"] = m.mu_prep ? m.mu_prep->at(i) : t.mu_prep;
      x["Dr_outside_dem_range"] = std::find(clamped.begin(), clamped.end(), t.lab->id) != clamped.end();
      x["e_dem"] = s.e_iso;
      if (tables.count(t.table_key())) x["Dr_dem_pct"] = tables.at(t.table_key()).Dr_of(s.e_iso);
      tj.push_back(x);
    }
    out["tests"] = tj;
    Json e = Json::object();
    e["prediction_J"] = ev[0].J;
    Json pt = Json::array();
    for (std::size_t t = 0; t < all.size(); ++t) pt.push_back(residual_json(tests_[all[t]], ev[0].mean[t]));
    e["prediction_tests"] = pt;
    Json errs = Json::object();
    errs["final"] = e;
    out["errors"] = errs;
    Json rt = Json::object();
    rt["simulations_run"] = run.n_run();
    rt["simulations_cached"] = run.n_cached();
    rt["wall_seconds"] = now_s() - t0;
    out["runtime"] = rt;
    std::ofstream(o_.out + "/report.json") << out.dump(1);
    {
      std::ofstream cv(o_.out + "/curves.csv");
      cv << std::setprecision(6) << curve_header(true);
      write_curve_rows(cv, tests_, all, ev, {"final"}, "prediction", c.report_measured);
      std::ofstream rs(o_.out + "/residuals.csv");
      rs << std::setprecision(6) << residual_header();
      write_residual_rows(rs, tests_, all, ev, {"final"}, "prediction");
    }
    std::ostringstream md;
    md << "# Prediction with a calibrated model\n\n";
    md << "Model: the `" << which_ << "` model of `" << o_.report << "/report.json`"
       << (model_.effect ? " (effect " + model_.effect->name + ")" : std::string(" (no effect)")) << ".  \n";
    md << "Dataset `" << ds_.folder << "` (" << ds_.tests.size() << " tests, fingerprint " << ds_.fingerprint() << ").  \n";
    md << "Command: `" << o_.command_line << "`\n\n";
    for (const auto& w : warnings_) md << "**Warning:** " << w << ".\n\n";
    if (!clamped.empty())
      md << "**Outside the DEM's density range** (prepared at the range's end, so not at the lab's state): "
         << join(clamped, ", ") << ".\n\n";
    md << "J = " << fixed(ev[0].J, 4) << " over " << all.size() << " tests (the report's normalisation: q/sigma3 "
       << num(scales_.q) << ", eps_v " << num(scales_.v) << " %).\n\n";
    md << "| test | sigma3 [kPa] | Dr lab [%] | mu_prep | e DEM | E_t | bias q/sigma3 | bias eps_v |\n|---|---|---|---|---|---|---|---|\n";
    for (std::size_t i = 0; i < tests_.size(); ++i) {
      const TestResidual& r = ev[0].mean[i];
      md << "| " << tests_[i].lab->id << " | " << num(tests_[i].lab->sigma3_kPa) << " | " << fixed(tests_[i].Dr_lab, 1)
         << " | " << num(m.mu_prep ? m.mu_prep->at(i) : tests_[i].mu_prep, 3) << " | " << fixed(ev[0].sim(i, 0).e_iso, 4)
         << " | " << fixed(r.err, 3) << " | " << fixed(r.bias1, 3) << " | " << fixed(r.bias2, 3) << " |\n";
    }
    md << "\n![curves](curves_final.png)\n\n![residuals](residuals.png)\n";
    md << "\n" << run.n_run() << " simulations run, " << run.n_cached() << " read from the cache, " << fixed(now_s() - t0, 0)
       << " s wall.\n";
    std::ofstream(o_.out + "/report.md") << md.str();
    std::printf("predict: J = %.4f over %zu tests; report in %s/report.md\n", ev[0].J, all.size(), o_.out.c_str());
    if (o_.plot) {
      const std::string cmd = o_.python + " " + std::string(DEM_SOURCE_DIR) + "/tools/calib_report.py " + o_.out +
                              " > " + o_.out + "/plot.log 2>&1";
      if (std::system(cmd.c_str()) != 0) log("warning: plotting failed (see " + o_.out + "/plot.log)");
    }
  }
  world_.barrier();
  return 0;
}

}  // namespace

int run_predict(const Comm& world, const PredictOptions& o) {
  const Json rep = read_report(o.report);
  check_code(rep, o.report + "/report.json");
  if (!rep.contains("calibration_config_toml")) throw InputError("--predict: the report records no calibration config");
  CalibConfig cc = CalibConfig::from_string(rep.at("calibration_config_toml").get<std::string>(), o.report + " (config)");
  Predictor p(world, o, rep, std::move(cc));
  return p.run();
}

}  // namespace dem::calib
