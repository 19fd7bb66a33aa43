#pragma once
// The loop's report writers (internal to src/calib/): report.json, report.md, curves.csv and
// residuals.csv, each from one LoopResult and the loop's fixed context.
#include <string>
#include <vector>

#include "dem/calib/closed_loop.hpp"
#include "loop_files.hpp"
#include "loop_result.hpp"

namespace dem::calib::loop {

/// What the writers read besides the result: the inputs the loop was run with.
struct ReportContext {
  const LoopOptions& o;
  const CalibConfig& c;
  const Config& solver;  ///< the base solver config ([solver] of the calibration config)
  const Dataset& ds;
  const std::vector<TestInfo>& tests;
  const std::vector<std::string>& notes;
  const Scales& scales;
  const EffectContext& ectx;
  const std::vector<FreeParam>& base_params;
  const std::vector<std::string>& not_applicable;
};

/// The names of LoopResult::models in the reports.
inline constexpr const char* kModelNames[3] = {"start", "base", "final"};

/// The structure of a residual over the tests idx (res[k] belongs to tests[idx[k]]): against sigma3,
/// the lab's relative density and the rubber content, the correlation and the least-squares slope of
/// each test's bias per quantity (from 3 tests on); along the grid, the mean signed residual in
/// each third of the tests' grids.
Json residual_structure(const std::vector<TestInfo>& tests, const std::vector<int>& idx, const std::vector<TestResidual>& res);

/// report.json.
Json report_json(const ReportContext& ctx, const LoopResult& R);
/// report.json "sizing" (diagnosis.sizing = auto): the budget chosen at the start point and the
/// resolving power at the calibrated point.
Json sizing_json(const Sizing& s, const Sizing& floor);
/// report.md.
std::string report_markdown(const ReportContext& ctx, const LoopResult& R);
/// curves.csv (long format; measured values only with run.report_measured) and residuals.csv in `dir`.
void write_report_csv(const ReportContext& ctx, const LoopResult& R, const std::string& dir);

}  // namespace dem::calib::loop
