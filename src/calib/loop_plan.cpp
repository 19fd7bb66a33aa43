// The loop's plan (loop_plan.hpp): the tests it uses, the calibration / validation split, the
// stages, the free parameters and the applicable candidates.
#include "loop_plan.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "loop.hpp"

namespace dem::calib::loop {

void split_tests(std::vector<TestInfo>& tests, const CalibConfig& c) {
  bool any_role = false;
  for (const auto& t : tests) any_role |= !t.lab->role.empty();
  if (!c.calibrate_tests.empty()) {
    for (auto& t : tests)
      t.cal = std::find(c.calibrate_tests.begin(), c.calibrate_tests.end(), t.lab->id) != c.calibrate_tests.end();
  } else if (any_role) {
    for (auto& t : tests) t.cal = t.lab->role == "calibrate";
  } else {
    std::vector<double> s3;
    if (!c.calibrate_sigma3_kPa.empty()) {
      s3 = c.calibrate_sigma3_kPa;
    } else {
      std::vector<double> all;
      for (const auto& t : tests) all.push_back(t.lab->sigma3_kPa);
      std::sort(all.begin(), all.end());
      s3 = {all[all.size() / 2]};
    }
    for (auto& t : tests)
      for (double s : s3) t.cal |= near(t.lab->sigma3_kPa, s, 0.02);
  }
  for (auto& t : tests) {
    if (!c.validate_tests.empty())
      t.val = std::find(c.validate_tests.begin(), c.validate_tests.end(), t.lab->id) != c.validate_tests.end();
    else if (any_role && c.calibrate_tests.empty())
      t.val = t.lab->role == "validate";
    else
      t.val = !t.cal;
    if (t.cal && t.val) throw InputError("test " + t.lab->id + " is both a calibration and a validation test");
  }
}

std::vector<Resolved> plan_stages(const std::vector<TestInfo>& tests, const std::vector<int>& cal, const CalibConfig& c,
                                  const std::function<FreeParam(const std::string&)>& param_for) {
  bool has_rubber = false, cal_shear = false;
  for (const auto& t : tests) has_rubber |= t.lab->rubber_pct > 0;
  for (int i : cal) cal_shear |= tests[i].target.shear;
  auto cal_with_rc = [&](double rc) {
    std::vector<int> v;
    for (int i : cal)
      if (std::fabs(tests[i].lab->rubber_pct - rc) <= 0.5) v.push_back(i);
    return v;
  };
  auto type_params = [&](const std::string& t, bool shear) {
    std::vector<FreeParam> v = {param_for("contact." + t + ".E_star")};
    if (shear) {
      v.push_back(param_for("contact." + t + ".mu"));
      v.push_back(param_for("contact." + t + ".mu_r"));
    }
    return v;
  };
  std::vector<Resolved> stages;
  if (!c.stages.empty()) {
    for (const auto& st : c.stages) {
      Resolved r;
      r.name = st.name;
      if (!st.tests.empty()) {
        for (const auto& id : st.tests) {
          bool found = false;
          for (std::size_t i = 0; i < tests.size(); ++i)
            if (tests[i].lab->id == id) {
              if (!tests[i].cal) throw InputError("stage '" + st.name + "': test " + id + " is not a calibration test");
              r.tests.push_back(static_cast<int>(i));
              found = true;
            }
          if (!found) throw InputError("stage '" + st.name + "': no usable test " + id);
        }
      } else if (!st.rubber_pct.empty()) {
        for (double rc : st.rubber_pct)
          for (int i : cal_with_rc(rc)) r.tests.push_back(i);
      } else {
        r.tests = cal;
      }
      if (r.tests.empty()) throw InputError("stage '" + st.name + "' selects no calibration test");
      for (const auto& k : st.params) r.params.push_back(param_for(k));
      stages.push_back(r);
    }
  } else if (!c.params.empty() || !has_rubber) {
    Resolved r;
    r.name = has_rubber ? "all" : "sand-sand";
    r.tests = cal;
    if (!c.params.empty())
      for (const auto& p : c.params) r.params.push_back(param_for(p.key));
    else
      r.params = type_params("ss", cal_shear);
    stages.push_back(r);
  } else {
    // the paper's staged strategy: sand-sand on pure sand, rubber-sand on the lower, rubber-rubber on the higher RC
    std::set<double> rcs;
    for (int i : cal) rcs.insert(std::round(tests[i].lab->rubber_pct * 100) / 100);
    std::vector<double> nz;
    for (double rc : rcs)
      if (rc > 0.5) nz.push_back(rc);
    if (rcs.count(0.0) || *rcs.begin() <= 0.5) stages.push_back({"sand-sand", cal_with_rc(0.0), type_params("ss", cal_shear)});
    if (!nz.empty()) stages.push_back({"rubber-sand", cal_with_rc(nz.front()), type_params("rs", cal_shear)});
    if (nz.size() > 1) stages.push_back({"rubber-rubber", cal_with_rc(nz.back()), type_params("rr", cal_shear)});
  }
  return stages;
}

void Loop::plan() {
  const CalibConfig& c = cc_;
  std::set<std::string> skip(c.skip_tests.begin(), c.skip_tests.end());
  c.check_test_ids(ds_, o_.config.empty() ? "calibration config" : o_.config);  // unknown ids are errors
  for (const auto& lt : ds_.tests) {
    if (skip.count(lt.id)) {
      notes_.push_back("test " + lt.id + " skipped ([data] skip)");
      continue;
    }
    const std::optional<TestInfo> ti = test_info(lt, ds_, notes_);
    if (!ti) continue;
    tests_.push_back(*ti);
  }
  if (tests_.empty()) throw InputError("no usable test in " + ds_.folder);
  for (auto& n : map_rates(tests_)) notes_.push_back(n);
  for (const auto& n : ds_.notes) notes_.push_back(n);  // what reading the dataset dropped or assumed
  split_tests(tests_, c);
  const std::vector<int> cal = indices(true);
  if (cal.empty()) throw InputError("no calibration test selected (check [data] calibrate / calibrate_sigma3_kPa)");
  std::vector<TestTarget> ct;
  std::vector<double> s3;
  bool has_shear = false, has_rubber = false;
  for (int i : cal) {
    ct.push_back(tests_[i].target);
    s3.push_back(tests_[i].lab->sigma3_kPa);
  }
  for (const auto& t : tests_) {
    has_shear |= t.target.shear;
    has_rubber |= t.lab->rubber_pct > 0;
  }
  std::sort(s3.begin(), s3.end());
  sigma_ref_ = s3[s3.size() / 2];
  scales_ = make_scales(ct);
  ectx_.sigma_ref_kPa = sigma_ref_;
  ectx_.has_rubber = has_rubber;
  ectx_.has_shear = has_shear;
  for (long s : c.noise_seeds)
    if (std::find(c.seeds.begin(), c.seeds.end(), s) != c.seeds.end())
      throw InputError("diagnosis.noise_seeds must differ from calibration.seeds (seed " + std::to_string(s) + ")");

  // stages and free parameters
  auto param_for = [&](const std::string& key) {
    for (const auto& p : c.params)
      if (p.key == key) {
        FreeParam q = p;
        if (!q.x0) q.x0 = std::clamp(base_.get_real(key), q.lo, q.hi);
        return q;
      }
    base_.get_real(key);  // unknown key -> InputError naming it
    return default_param(key, base_.get_real(key));
  };
  stages_ = plan_stages(tests_, cal, c, param_for);
  for (const auto& st : stages_)
    for (const auto& p : st.params) {
      bool dup = false;
      for (const auto& q : base_params_) dup |= q.key == p.key;
      if (!dup) base_params_.push_back(p);
    }
  for (const auto& name : c.candidates) {
    const Effect& e = find_effect(name);
    if (e.applicable(ectx_))
      candidates_.push_back(&e);
    else
      not_applicable_.push_back(e.name);
  }
  // every simulation config must be valid now (e.g. a reduced box too small for rubber)
  for (const auto& t : tests_) request(t, start_model(), c.seeds.front(), "");
}

}  // namespace dem::calib::loop
