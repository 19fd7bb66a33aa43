#pragma once
// The loop's plan (internal to src/calib/): which tests calibrate and which are held out, and the
// stages of the base calibration. Loop::plan (loop_plan.cpp) applies them to a dataset.
#include <functional>
#include <string>
#include <vector>

#include "dem/calib/calib_config.hpp"
#include "loop_core.hpp"

namespace dem::calib::loop {

/// The calibration / validation split, in this order of precedence: [data] calibrate (test ids),
/// else the tests' own role column ("calibrate" / "validate"), else [data] calibrate_sigma3_kPa,
/// else the median sigma3 of the tests (within 2 %). Held out: [data] validate, else the role
/// "validate" when roles decide, else every test that does not calibrate. A test in both sets is an
/// InputError.
void split_tests(std::vector<TestInfo>& tests, const CalibConfig& c);

/// The stages of the base calibration on the calibration tests `cal`: the config's [[stage]]
/// tables; else one stage over [calibration] params (or, for pure sand, E*, mu and mu_r of ss; E*
/// only without shear tests); else the paper's staged strategy for mixtures: sand-sand on RC 0,
/// rubber-sand on the lowest and rubber-rubber on the highest nonzero rubber content.
/// `param_for` gives a solver key's free parameter (bounds, start). Stages that select no test, or
/// name a test that is not a calibration test, are InputErrors.
std::vector<Resolved> plan_stages(const std::vector<TestInfo>& tests, const std::vector<int>& cal, const CalibConfig& c,
                                  const std::function<FreeParam(const std::string&)>& param_for);

}  // namespace dem::calib::loop
