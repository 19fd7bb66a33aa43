// curves.csv and residuals.csv of the closed loop (loop_report.hpp).
#include <fstream>
#include <iomanip>

#include "loop_report.hpp"

namespace dem::calib::loop {

void write_report_csv(const ReportContext& ctx, const LoopResult& R, const std::string& dir) {
  const CalibConfig& c = ctx.c;
  const std::vector<int>& cal = R.cal;
  const std::vector<int>& val = R.val;
  const std::vector<Eval>& ecal = R.ecal;
  const std::vector<Eval>& evalv = R.evalv;
  const std::vector<Model>& models = R.models;
  const char* const* mnames = kModelNames;
  std::ofstream cv(dir + "/curves.csv");
  cv << std::setprecision(6);
  // measured values only when the data may be redistributed (run.report_measured). Without it
  // the file carries the simulated curves only: a per-point residual next to the simulated value
  // would give the measured value back (measured = simulated - residual).
  cv << curve_header(c.report_measured);
  const std::vector<std::string> names(mnames, mnames + models.size());
  write_curve_rows(cv, ctx.tests, cal, ecal, names, "calibration", c.report_measured);
  if (!val.empty()) write_curve_rows(cv, ctx.tests, val, evalv, names, "validation", c.report_measured);
  std::ofstream rs(dir + "/residuals.csv");
  rs << std::setprecision(6);
  rs << residual_header();
  write_residual_rows(rs, ctx.tests, cal, ecal, names, "calibration");
  if (!val.empty()) write_residual_rows(rs, ctx.tests, val, evalv, names, "validation");
}

}  // namespace dem::calib::loop
