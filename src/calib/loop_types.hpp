#pragma once
// The closed loop's vocabulary (internal to src/calib/): a model point, the per-test state, a
// stage, an evaluation, and the number formatting of the reports.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <ostream>
#include <tuple>
#include <vector>

#include <nlohmann/json.hpp>

#include "dem/calib/calib_config.hpp"
#include "dem/calib/dataset.hpp"
#include "dem/calib/effects.hpp"
#include "dem/calib/objective.hpp"
#include "dem/calib/sim_runner.hpp"
#include "dem/calib/state_map.hpp"
#include "dem/core/error.hpp"
#include "dem/core/version.hpp"
#include "dem/parallel/comm.hpp"

namespace dem::calib::loop {

using Json = nlohmann::ordered_json;  // Debian nlohmann-json3-dev; objects keep insertion order

inline double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

inline std::string num(double x, int prec = 4) {
  std::ostringstream o;
  o << std::setprecision(prec) << x;
  return o.str();
}
inline std::string fixed(double x, int d = 3) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(d) << x;
  return o.str();
}

/// A point of the model: the base free parameters (solver keys) and, optionally, one effect.
struct Model {
  std::vector<std::string> keys;
  std::vector<double> x;
  const Effect* effect = nullptr;
  std::vector<double> ev;
  /// Its own preparation friction per test (index into the loop's tests), measured with its effect
  /// on (mapping.remap_effects); null = the loop's current mapping (TestInfo::mu_prep).
  std::shared_ptr<const std::vector<double>> mu_prep;
  double get(const std::string& k) const {
    for (std::size_t i = 0; i < keys.size(); ++i)
      if (keys[i] == k) return x[i];
    throw Error("model has no parameter " + k);
  }
  void set(const std::string& k, double v) {
    for (std::size_t i = 0; i < keys.size(); ++i)
      if (keys[i] == k) {
        x[i] = v;
        return;
      }
    keys.push_back(k);
    x.push_back(v);
  }
  Json json() const {
    Json j = Json::object();
    for (std::size_t i = 0; i < keys.size(); ++i) j[keys[i]] = x[i];
    if (effect) {
      Json e = Json::object();
      for (std::size_t i = 0; i < ev.size(); ++i) e[effect->params[i].name] = ev[i];
      j["effect:" + effect->name] = e;
    }
    return j;
  }
};

/// A density table is measured per (rubber content by mass [%], preparation stress [kPa], specimen
/// slenderness H/D; 0 = the solver's sample.box_mm): the walls' share of the sample moves its e.
struct TableKey {
  double rc = 0, sigma = 0, hd = 0;
  bool operator<(const TableKey& o) const { return std::tie(rc, sigma, hd) < std::tie(o.rc, o.sigma, o.hd); }
};

struct TestInfo {
  const LabTest* lab = nullptr;
  TestTarget target;
  double Dr_lab = 70;
  bool Dr_default = false;
  double mu_prep = 0.01;
  bool clamped = false;
  bool cal = false, val = false;
  double rate_factor = 1;  ///< shear.inertial_number multiplier: strain rate / rate_ref (rate mapping)
  /// The stress the test is prepared (isotropically compressed) to: sigma3, or the first level of an isotropic test.
  double prep_sigma() const { return target.shear ? lab->sigma3_kPa : target.grid.front(); }
  TableKey table_key() const { return {lab->rubber_pct, prep_sigma(), lab->h_over_d.value_or(0.0)}; }
};

struct Resolved {
  std::string name;
  std::vector<int> tests;  // indices into tests_
  std::vector<FreeParam> params;
};

/// One evaluation: residuals of a set of tests (seed mean and per seed) at one model.
struct Eval {
  std::vector<int> tests;
  std::vector<TestResidual> mean;
  std::vector<std::vector<TestResidual>> per_seed;  // [seed][test]
  std::vector<SimResult> store;  // [test * n_seeds + seed]
  std::size_t n_seeds = 1;
  double J = 0;
  const SimResult& sim(std::size_t t, std::size_t s) const { return store[t * n_seeds + s]; }
};

inline Json residual_json(const TestInfo& t, const TestResidual& r) {
  Json j = Json::object();
  j["test_id"] = t.lab->id;
  j["err"] = r.err;
  j["rmse_1"] = r.rmse1;
  j["rmse_2"] = r.rmse2;
  j["bias_1"] = r.bias1;
  j["bias_2"] = r.bias2;
  j["failed"] = r.failed;
  if (r.failed) j["error"] = r.error;
  return j;
}

inline std::string join(const std::vector<std::string>& v, const std::string& sep) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : sep) + x;
  return s;
}

inline bool near(double a, double b, double rel) { return std::fabs(a - b) <= rel * std::max(std::fabs(a), std::fabs(b)) + 1e-12; }


/// A model point from its report/truth-file form (Model::json): solver keys -> values, and
/// "effect:<name>" -> {parameter name: value}. `what` names the source in errors; `base` checks
/// that every key is a solver key.
inline Model model_from_json(const Json& j, const Config& base, const std::string& what) {
  if (!j.is_object()) throw InputError(what + ": the parameters are not an object");
  Model m;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string k = it.key();
    if (k.rfind("effect:", 0) == 0) {
      const Effect& e = find_effect(k.substr(7));
      m.effect = &e;
      for (const auto& p : e.params) {
        if (!it.value().contains(p.name)) throw InputError(what + ": effect " + e.name + " has no value of " + p.name);
        m.ev.push_back(it.value().at(p.name).get<double>());
      }
    } else {
      base.get_real(k);  // an unknown solver key is an error naming it
      m.set(k, it.value().get<double>());
    }
  }
  return m;
}

}  // namespace dem::calib::loop
