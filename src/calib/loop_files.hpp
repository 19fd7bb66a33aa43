#pragma once
// The closed loop's files (internal to src/calib/): the output folder rule, the rows of curves.csv
// and residuals.csv, and what a report records of its tables, config, code and dataset. Shared by
// the loop's report writers and the prediction from a report.
#include "loop_types.hpp"

namespace dem::calib::loop {

/// Create the (empty) output folder `dir`: refused when it holds files and `overwrite` is off.
/// Collective: the error is raised on every rank.
inline void open_output_folder(const Comm& world, const std::string& dir, bool overwrite) {
  std::string err;
  if (world.is_master()) {
    try {
      if (std::filesystem::exists(dir) && !std::filesystem::is_empty(dir) && !overwrite)
        throw InputError("output folder '" + dir + "' is not empty; pass --overwrite or choose another");
      std::filesystem::create_directories(dir);
    } catch (const std::exception& e) {
      err = e.what();
    }
  }
  world.bcast_string(err);
  if (!err.empty()) throw InputError(err);
}

/// curves.csv rows (long format) of the tests `ids` of `tests` under the models of `ev`, named by
/// `names`. With `measured` the lab values are written too (run.report_measured).
inline void write_curve_rows(std::ostream& cv, const std::vector<TestInfo>& tests, const std::vector<int>& ids,
                             const std::vector<Eval>& ev, const std::vector<std::string>& names, const char* set,
                             bool measured) {
  auto col = [&](double meas) -> std::string {
    if (!measured) return "";
    std::ostringstream o;
    o << std::setprecision(6) << meas << ",";
    return o.str();
  };
  for (std::size_t k = 0; k < ev.size(); ++k)
    for (std::size_t t = 0; t < ids.size(); ++t) {
      const TestInfo& ti = tests[ids[t]];
      const TestResidual& r = ev[k].mean[t];
      for (std::size_t g = 0; g < ti.target.grid.size(); ++g) {
        cv << ti.lab->id << "," << set << "," << names[k] << "," << (ti.target.shear ? "q_over_sigma3" : "iso_epsv_pct")
           << "," << ti.target.grid[g] << "," << col(ti.target.meas1[g]) << (r.failed ? NAN : r.sim1[g]) << "\n";
        if (ti.target.shear)
          cv << ti.lab->id << "," << set << "," << names[k] << ",epsv_pct," << ti.target.grid[g] << ","
             << col(ti.target.meas2[g]) << (r.failed ? NAN : r.sim2[g]) << "\n";
      }
    }
}

/// The header of curves.csv.
inline std::string curve_header(bool measured) {
  return std::string("test_id,set,model,quantity,x,") + (measured ? "measured," : "") + "simulated\n";
}

/// residuals.csv rows: one per test and model.
inline void write_residual_rows(std::ostream& rs, const std::vector<TestInfo>& tests, const std::vector<int>& ids,
                                const std::vector<Eval>& ev, const std::vector<std::string>& names, const char* set) {
  for (std::size_t k = 0; k < ev.size(); ++k)
    for (std::size_t t = 0; t < ids.size(); ++t) {
      const TestInfo& ti = tests[ids[t]];
      const TestResidual& r = ev[k].mean[t];
      rs << ti.lab->id << "," << set << "," << names[k] << "," << ti.lab->sigma3_kPa << "," << ti.Dr_lab << ","
         << ti.lab->rubber_pct << "," << r.err << "," << r.bias1 << "," << r.rmse1 << "," << r.bias2 << "," << r.rmse2
         << "\n";
    }
}

/// The header of residuals.csv.
inline const char* residual_header() {
  return "test_id,set,model,sigma3_kPa,Dr_pct,rubber_pct,err,bias_1,rmse_1,bias_2,rmse_2\n";
}

/// The density tables as report.json writes them.
inline Json tables_json(const std::map<TableKey, DensityTable>& tbs) {
  Json mj = Json::array();
  for (const auto& [key, tb] : tbs) {
    Json t = Json::object();
    t["rubber_pct"] = key.rc;
    t["sigma_kPa"] = tb.sigma_kPa;
    if (key.hd > 0) t["H_over_D"] = key.hd;
    t["mu_prep"] = tb.mu;
    t["e"] = tb.e;
    t["e_raw"] = tb.e_raw;
    t["e_min_dem"] = tb.e_min();
    t["e_max_dem"] = tb.e_max();
    mj.push_back(t);
  }
  return mj;
}

/// The text of a calibration config file ("" for none: every key at its default).
inline std::string config_text(const std::string& path) {
  if (path.empty()) return "";
  std::ifstream f(path);
  if (!f) throw InputError("cannot read the calibration config '" + path + "'");
  std::ostringstream o;
  o << f.rdbuf();
  return o.str();
}

/// The project version: the code version up to its git description ("0.1.0 (abc123)" -> "0.1.0").
inline std::string project_version() {
  const std::string v = code_version_string();
  return v.substr(0, v.find(" ("));
}

/// What a report records of the code that made it: a report's model can be run again (--predict)
/// by a code of the same project version and simulation epoch (sim_runner.hpp kCacheEpoch: the
/// same request gives the same simulation); the git description is informative.
inline Json code_json() {
  Json j = Json::object();
  j["version"] = code_version_string();
  j["project_version"] = project_version();
  j["simulation_epoch"] = kCacheEpoch;
  return j;
}

/// What a report says of the dataset it read.
inline Json dataset_json(const Dataset& ds, const std::vector<std::string>& notes) {
  Json dj = Json::object();
  dj["folder"] = ds.folder;
  dj["manifest"] = ds.manifest;
  dj["fingerprint"] = ds.fingerprint();
  dj["n_tests"] = ds.tests.size();
  dj["notes"] = notes;
  dj["index_properties"] = ds.index;
  return dj;
}

}  // namespace dem::calib::loop
