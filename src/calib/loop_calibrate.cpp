// The loop's optimisation steps (loop.hpp): staged BOBYQA over the base parameters, the
// Gauss-Newton recalibration on the stacked residual, and the joint stage of an effect with them.
#include <algorithm>

#include "loop.hpp"

namespace dem::calib::loop {

namespace {
bool is_effect_key(const std::string& key) { return key.rfind("effect:", 0) == 0; }
std::size_t effect_index(const std::string& key) { return std::stoul(key.substr(key.rfind(':') + 1)); }
/// The stage's free parameters of m (parameter units), clamped into their bounds.
std::vector<double> stage_x(const Model& m, const ParamSpace& sp) {
  std::vector<double> x0;
  for (const auto& p : sp.p)
    x0.push_back(std::clamp(is_effect_key(p.key) ? m.ev.at(effect_index(p.key)) : m.get(p.key), p.lo, p.hi));
  return x0;
}
/// " key=value ..." of a stage point, for the progress log.
std::string point_text(const ParamSpace& sp, const std::vector<double>& x) {
  std::string t;
  for (std::size_t i = 0; i < x.size(); ++i) t += " " + sp.p[i].key + "=" + num(x[i]);
  return t;
}
/// m with the stage's free parameters set to x.
Model with_x(Model m, const ParamSpace& sp, const std::vector<double>& x) {
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (is_effect_key(sp.p[i].key))
      m.ev.at(effect_index(sp.p[i].key)) = x[i];
    else
      m.set(sp.p[i].key, x[i]);
  }
  return m;
}
/// One stage's record in the report's traces (every evaluated point).
Json stage_trace(const Resolved& st, const std::vector<TestInfo>& tests, const ParamSpace& sp, const std::vector<double>& x0,
                 const OptResult& r, const std::string& method) {
  Json s = Json::object();
  s["stage"] = st.name;
  s["method"] = method;
  Json ids = Json::array();
  for (int t : st.tests) ids.push_back(tests[t].lab->id);
  s["tests"] = ids;
  Json keys = Json::array();
  for (const auto& p : sp.p) {
    Json pj = Json::object();
    pj["key"] = p.key;
    pj["lo"] = p.lo;
    pj["hi"] = p.hi;
    pj["log"] = p.log;
    keys.push_back(pj);
  }
  s["params"] = keys;
  s["start"] = x0;
  s["best"] = r.x;
  s["J_best"] = r.J;
  s["evals"] = r.evals;
  s["restarts"] = r.restarts;
  s["status"] = r.status;
  Json tr = Json::array();
  for (std::size_t i = 0; i < r.trace_J.size(); ++i) {
    Json row = Json::object();
    row["x"] = r.trace_x[i];
    row["J"] = r.trace_J[i];
    tr.push_back(row);
  }
  s["trace"] = tr;
  return s;
}
}  // namespace

Model Loop::calibrate(SimRunner& run, const Model& start, const std::vector<Resolved>& stages, int maxeval,
                      double rho_begin, Json& trace, const std::vector<long>& seeds) {
  const std::vector<long>& sd = seeds.empty() ? cc_.seeds : seeds;
  Model m = start;
  for (const auto& st : stages) {
    ParamSpace sp;
    sp.p = st.params;
    const std::vector<double> x0 = stage_x(m, sp);
    int it = 0;
    auto f = [&](const std::vector<double>& x) {
      const Eval e = std::move(evaluate(run, tests_, {with_x(m, sp, x)}, st.tests, sd, st.name + " it" + std::to_string(++it))[0]);
      log("stage " + st.name + " eval " + std::to_string(it) + ": J = " + fixed(e.J, 4) + " at" + point_text(sp, x));
      return e.J;
    };
    log("stage " + st.name + ": BOBYQA over " + std::to_string(sp.size()) + " parameter(s) on " +
        std::to_string(st.tests.size()) + " test(s), at most " + std::to_string(maxeval) + " evaluations");
    const OptResult r = minimize_bobyqa(f, sp, x0, maxeval, rho_begin, std::min(cc_.rho_end, 0.5 * rho_begin), cc_.restart);
    m = with_x(m, sp, r.x);
    trace.push_back(stage_trace(st, tests_, sp, x0, r, "bobyqa"));
    log("stage " + st.name + " done: J = " + fixed(r.J, 4) + " after " + std::to_string(r.evals) + " evaluations (" +
        r.status + ")");
  }
  return m;
}

Model Loop::refit_gauss_newton(SimRunner& run, const Model& start, const Resolved& st, int maxeval, double radius,
                               Json& trace) {
  ParamSpace sp;
  sp.p = st.params;
  const std::vector<double> x0 = stage_x(start, sp);
  int it = 0;
  ResidualBatch f = [&](const std::vector<std::vector<double>>& xs) {
    std::vector<Model> ms;
    for (const auto& x : xs) ms.push_back(with_x(start, sp, x));
    const std::vector<Eval> ev = evaluate(run, tests_, ms, st.tests, cc_.seeds, st.name + " gn" + std::to_string(++it));
    std::vector<std::vector<double>> out;
    for (std::size_t k = 0; k < ev.size(); ++k) {
      log("stage " + st.name + " batch " + std::to_string(it) + " point " + std::to_string(k + 1) + ": J = " +
          fixed(ev[k].J, 4) + " at" + point_text(sp, xs[k]));
      out.push_back(stacked(ev[k].mean, cc_));
    }
    return out;
  };
  log("stage " + st.name + ": Gauss-Newton over " + std::to_string(sp.size()) + " parameter(s) on " +
      std::to_string(st.tests.size()) + " test(s), at most " + std::to_string(maxeval) + " evaluations");
  const OptResult r = minimize_gauss_newton(f, sp, x0, maxeval, radius, cc_.fd_rel_step, cc_.rho_end);
  trace.push_back(stage_trace(st, tests_, sp, x0, r, "gauss-newton"));
  log("stage " + st.name + " done: J = " + fixed(r.J, 4) + " after " + std::to_string(r.evals) + " evaluations (" +
      r.status + ")");
  return with_x(start, sp, r.x);
}

Resolved Loop::joint_stage(const Effect* e, const std::vector<int>& cal) const {
  Resolved joint;
  joint.name = "with-" + e->name;
  joint.tests = cal;
  joint.params = base_params_;
  for (std::size_t i = 0; i < e->params.size(); ++i) {
    const EffectParam& p = e->params[i];
    if (p.discrete) continue;  // a switch stays on (its value is set in the start model)
    FreeParam fp;
    fp.key = "effect:" + e->name + ":" + std::to_string(i);
    fp.lo = p.lo;
    fp.hi = p.hi;
    fp.log = false;
    joint.params.push_back(fp);
  }
  return joint;
}

}  // namespace dem::calib::loop
