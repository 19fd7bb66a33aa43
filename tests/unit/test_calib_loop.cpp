// The closed loop's parts, one at a time, without a solver run: the plan (calibration / validation
// split and staging), the verdict, the residual structure and the report writers.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "calib/loop_plan.hpp"
#include "calib/loop_report.hpp"
#include "calib/loop_verdict.hpp"
#include "dem/core/error.hpp"

using namespace dem;
using namespace dem::calib;
using namespace dem::calib::loop;

namespace {

LabTest lab(const std::string& id, double s3, double rc = 0, const std::string& role = "") {
  LabTest t;
  t.id = id;
  t.sigma3_kPa = s3;
  t.rubber_pct = rc;
  t.role = role;
  return t;
}

std::vector<TestInfo> infos(const std::vector<LabTest>& labs, bool shear = true) {
  std::vector<TestInfo> v;
  for (const auto& l : labs) {
    TestInfo t;
    t.lab = &l;
    t.target.lab = &l;
    t.target.shear = shear;
    t.target.grid = shear ? std::vector<double>{1, 2, 3} : std::vector<double>{l.sigma3_kPa, 2 * l.sigma3_kPa};
    t.target.meas1 = {1.0, 2.0, 3.0};
    t.target.meas2 = shear ? std::vector<double>{0.1, 0.0, -0.1} : std::vector<double>{};
    v.push_back(t);
  }
  return v;
}

FreeParam param(const std::string& key) {
  FreeParam p;
  p.key = key;
  p.x0 = 1.0;
  return p;
}

std::vector<std::string> stage_keys(const Resolved& r) {
  std::vector<std::string> k;
  for (const auto& p : r.params) k.push_back(p.key);
  return k;
}

Candidate confirmed(const char* effect, double pen, double J, bool at_off = false) {
  Candidate c;
  c.e = &find_effect(effect);
  c.confirmed = true;
  c.pen_conf = pen;
  c.J_conf = J;
  c.at_off = at_off;
  return c;
}

}  // namespace

TEST(CalibLoopPlan, TheMedianStressCalibratesAndTheRestIsHeldOut) {
  const std::vector<LabTest> labs = {lab("a", 50), lab("b", 100), lab("c", 200), lab("d", 101)};
  std::vector<TestInfo> t = infos(labs);
  split_tests(t, CalibConfig());
  EXPECT_FALSE(t[0].cal);
  EXPECT_TRUE(t[1].cal);  // the median of 50, 100, 101, 200 is 101: 100 lies within 2 %
  EXPECT_FALSE(t[2].cal);
  EXPECT_TRUE(t[3].cal);
  for (const auto& x : t) EXPECT_NE(x.cal, x.val) << x.lab->id;
}

TEST(CalibLoopPlan, TestIdsOverRolesOverStresses) {
  const std::vector<LabTest> labs = {lab("a", 50, 0, "calibrate"), lab("b", 100, 0, "validate"), lab("c", 200)};
  {
    std::vector<TestInfo> t = infos(labs);
    split_tests(t, CalibConfig());  // roles decide: an unmarked test is in neither set
    EXPECT_TRUE(t[0].cal && !t[0].val);
    EXPECT_TRUE(!t[1].cal && t[1].val);
    EXPECT_TRUE(!t[2].cal && !t[2].val);
  }
  {
    CalibConfig c;
    c.calibrate_tests = {"c"};
    std::vector<TestInfo> t = infos(labs);
    split_tests(t, c);  // ids decide: every other test is held out
    EXPECT_TRUE(!t[0].cal && t[0].val);
    EXPECT_TRUE(!t[1].cal && t[1].val);
    EXPECT_TRUE(t[2].cal && !t[2].val);
    c.validate_tests = {"c"};
    std::vector<TestInfo> u = infos(labs);
    EXPECT_THROW(split_tests(u, c), InputError);  // both sets
  }
}

TEST(CalibLoopPlan, AMixtureIsCalibratedInThePapersStages) {
  const std::vector<LabTest> labs = {lab("cs", 100, 0), lab("rs10", 100, 10), lab("rs30", 100, 30), lab("rs30b", 100, 30)};
  const std::vector<TestInfo> t = infos(labs);
  const std::vector<int> cal = {0, 1, 2, 3};
  const std::vector<Resolved> st = plan_stages(t, cal, CalibConfig(), param);
  ASSERT_EQ(st.size(), 3u);
  EXPECT_EQ(st[0].name, "sand-sand");
  EXPECT_EQ(st[0].tests, std::vector<int>({0}));
  EXPECT_EQ(stage_keys(st[0]), std::vector<std::string>({"contact.ss.E_star", "contact.ss.mu", "contact.ss.mu_r"}));
  EXPECT_EQ(st[1].name, "rubber-sand");
  EXPECT_EQ(st[1].tests, std::vector<int>({1}));
  EXPECT_EQ(st[1].params[0].key, "contact.rs.E_star");
  EXPECT_EQ(st[2].name, "rubber-rubber");
  EXPECT_EQ(st[2].tests, std::vector<int>({2, 3}));
  EXPECT_EQ(st[2].params[0].key, "contact.rr.E_star");
}

TEST(CalibLoopPlan, IsotropicSandCalibratesTheModulusOnlyAndBadStagesAreNamed) {
  const std::vector<LabTest> labs = {lab("i1", 50), lab("i2", 100)};
  const std::vector<TestInfo> iso = infos(labs, false);
  const std::vector<Resolved> st = plan_stages(iso, {0, 1}, CalibConfig(), param);
  ASSERT_EQ(st.size(), 1u);
  EXPECT_EQ(stage_keys(st[0]), std::vector<std::string>({"contact.ss.E_star"}));

  std::vector<TestInfo> t = infos(labs);
  t[0].cal = true;
  CalibConfig c;
  CalibStage s;
  s.name = "held";
  s.tests = {"i2"};  // not a calibration test
  s.params = {"contact.ss.mu"};
  c.stages = {s};
  try {
    plan_stages(t, {0}, c, param);
    FAIL() << "a stage on a held-out test was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("stage 'held': test i2 is not a calibration test"), std::string::npos) << e.what();
  }
  c.stages[0].tests = {"zz"};
  EXPECT_THROW(plan_stages(t, {0}, c, param), InputError);
}

TEST(CalibLoopVerdict, NothingIsAddedWhenTheBaseFitsToWithinTheNoise) {
  const Verdict v = decide_verdict({confirmed("cohesion", 50.0, 0.05)}, 0.10, 0.12, CalibConfig());
  EXPECT_EQ(v.winner, -1);
  EXPECT_FALSE(v.beyond_noise);
  EXPECT_EQ(v.text.rfind("no effect is added: the base model fits to within the noise (J 0.1000 <= noise-only J 0.1200)", 0), 0u)
      << v.text;
}

TEST(CalibLoopVerdict, TheWinnerBeatsTheNoiseLowersJAndIsNamed) {
  // stiffening has the larger whitened gain but raises J; cohesion lowers J and explains most of
  // the residual beyond the noise ((0.3^2 - 0.15^2) / (0.3^2 - 0.1^2) = 0.84)
  const std::vector<Candidate> c = {confirmed("stiffening", 9.0, 0.31), confirmed("cohesion", 5.0, 0.15),
                                    confirmed("platen", 20.0, 0.12, true)};
  const Verdict v = decide_verdict(c, 0.30, 0.10, CalibConfig());
  EXPECT_EQ(v.winner, 1);
  EXPECT_TRUE(v.beyond_noise);
  EXPECT_NE(v.text.find("the residual points to 'cohesion'"), std::string::npos) << v.text;
  EXPECT_NE(v.text.find("J 0.3000 -> 0.1500"), std::string::npos) << v.text;
}

TEST(CalibLoopVerdict, WithoutAWinnerEachCandidateThatBeatTheNoiseIsGivenItsReason) {
  const std::vector<Candidate> c = {confirmed("stiffening", 9.0, 0.31), confirmed("cohesion", 5.0, 0.29),
                                    confirmed("platen", 20.0, 0.12, true)};
  const Verdict v = decide_verdict(c, 0.30, 0.10, CalibConfig());
  EXPECT_EQ(v.winner, -1);
  EXPECT_NE(v.text.find("no candidate explains 25 % of the residual beyond the noise"), std::string::npos) << v.text;
  EXPECT_NE(v.text.find("cohesion (J 0.3000 -> 0.2900: 7.4 %)"), std::string::npos) << v.text;
  EXPECT_NE(v.text.find("stiffening (J 0.3000 -> 0.3100) lowered the noise-whitened residual but raised J"), std::string::npos)
      << v.text;
  EXPECT_EQ(v.text.find("platen"), std::string::npos) << "an effect refitted to off is a base-model point";
  const Verdict none = decide_verdict({confirmed("cohesion", -1.0, 0.2)}, 0.30, 0.10, CalibConfig());
  EXPECT_EQ(none.text, "no effect is added: no candidate beats the noise");
}

TEST(CalibLoopVerdict, ALoopThatSizedItselfDoesNotCallNoEffectBelowItsResolvingPower) {
  Sizing floor;
  floor.done = true;
  floor.resolvable = false;
  floor.why = "the mean of 1 resolves 7 % and 0.1 %; 2 samples per test would resolve them";
  const Verdict v = decide_verdict({confirmed("cohesion", -1.0, 0.2)}, 0.30, 0.10, CalibConfig(), &floor);
  EXPECT_EQ(v.winner, -1);
  EXPECT_EQ(v.text.rfind("not resolvable at this budget: " + floor.why + "; no effect is added", 0), 0u) << v.text;
  floor.resolvable = true;
  EXPECT_EQ(decide_verdict({confirmed("cohesion", -1.0, 0.2)}, 0.30, 0.10, CalibConfig(), &floor).text,
            "no effect is added: no candidate beats the noise");
  // a winner stands whatever the floor
  floor.resolvable = false;
  const std::vector<Candidate> c = {confirmed("cohesion", 5.0, 0.15)};
  EXPECT_EQ(decide_verdict(c, 0.30, 0.10, CalibConfig(), &floor).winner, 0);
}

TEST(CalibLoopStructure, BiasSlopeAndCorrelationAgainstStressAndTheThirdsOfTheGrid) {
  const std::vector<LabTest> labs = {lab("a", 50), lab("b", 100), lab("c", 200)};
  const std::vector<TestInfo> t = infos(labs);
  std::vector<TestResidual> res(3);
  for (int k = 0; k < 3; ++k) {
    res[k].bias1 = 0.002 * labs[k].sigma3_kPa;  // exactly linear in sigma3
    res[k].bias2 = 0.1 - 0.001 * labs[k].sigma3_kPa;
    res[k].r1 = {1.0, 2.0, 3.0};
    res[k].r2 = {-1.0, 0.0, 1.0};
  }
  const Json j = residual_structure(t, {0, 1, 2}, res);
  EXPECT_NEAR(j["sigma3_kPa"]["bias_1"]["slope_per_unit"].get<double>(), 0.002, 1e-15);
  EXPECT_NEAR(j["sigma3_kPa"]["bias_1"]["correlation"].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(j["sigma3_kPa"]["bias_2"]["correlation"].get<double>(), -1.0, 1e-12);
  EXPECT_EQ(j["sigma3_kPa"]["bias_2"]["n_tests"].get<int>(), 3);
  EXPECT_FALSE(j["Dr_pct"].contains("bias_1"));  // every test at the same Dr: no slope
  EXPECT_EQ(j["along_the_grid"]["quantity_1_thirds"], Json({1.0, 2.0, 3.0}));
  EXPECT_EQ(j["along_the_grid"]["quantity_2_thirds"], Json({-1.0, 0.0, 1.0}));
  const Json two = residual_structure(t, {0, 1}, {res[0], res[1]});
  EXPECT_FALSE(two["sigma3_kPa"].contains("bias_1")) << "a slope needs three tests";
}

namespace {

/// A loop result of two models on one calibration and one held-out test, no candidate confirmed.
struct ReportFixture {
  std::vector<LabTest> labs = {lab("cal1", 100), lab("val1", 200)};
  std::vector<TestInfo> tests = infos(labs);
  LoopOptions o;
  CalibConfig c;
  Config solver = c.base_solver_config();
  Dataset ds;
  std::vector<std::string> notes = {"a note"};
  Scales scales;
  EffectContext ectx;
  std::vector<FreeParam> base_params = {param("contact.ss.mu")};
  std::vector<std::string> not_applicable = {"cohesion"};
  LoopResult R;

  Eval eval(int test, double err, double e_iso) const {
    Eval ev;
    ev.tests = {test};
    TestResidual r;
    r.err = err;
    r.r1 = {0.1, 0.2, 0.3};
    r.r2 = {0.0, 0.0, 0.0};
    r.sim1 = {1.1, 2.2, 3.3};
    r.sim2 = {0.1, 0.0, -0.1};
    ev.mean = {r};
    ev.per_seed = {{r}};
    SimResult s;
    s.ok = true;
    s.e_iso = e_iso;
    s.n_particles = 123;
    ev.store = {s};
    ev.J = err;
    return ev;
  }

  ReportFixture() {
    ds.folder = "data";
    ds.manifest = "data/tests.csv";
    tests[0].cal = true;
    tests[1].val = true;
    R.cal = {0};
    R.val = {1};
    R.m0.set("contact.ss.mu", 0.5);
    for (const auto& t : tests)
      R.tables[t.table_key()] = DensityTable::from_measurements(0, t.lab->sigma3_kPa, {0.0, 0.5}, {0.6, 0.8});
    R.confirm.null_model = R.m0;
    R.confirm.null_model.set("contact.ss.mu", 0.4);
    R.confirm.J_null = 0.25;
    R.screen.noise.n = 6;
    R.screen.noise.n_eff = 3;
    R.screen.noise.n_seeds = 2;
    R.screen.noise.sd.assign(6, 0.05);
    R.screen.base = eval(0, 0.3, 0.7);
    R.verdict.text = "no effect is added: no candidate beats the noise";
    R.verdict.J_noise = std::sqrt(6 * 0.05 * 0.05);
    R.models = {R.m0, R.confirm.null_model};
    R.ecal = {eval(0, 0.5, 0.7), eval(0, 0.25, 0.7)};
    R.evalv = {eval(1, 0.6, 0.75), eval(1, 0.35, 0.75)};
    R.runtime = {3, 4, 5.0, 6.0, 1};
  }
  ReportContext ctx() const { return {o, c, solver, ds, tests, notes, scales, ectx, base_params, not_applicable}; }
};

}  // namespace

TEST(CalibLoopReport, JsonCarriesTheErrorsVerdictAndTheTestsState) {
  ReportFixture f;
  const Json j = report_json(f.ctx(), f.R);
  EXPECT_EQ(j["errors"]["start"]["calibration_J"].get<double>(), 0.5);
  EXPECT_EQ(j["errors"]["base"]["validation_J"].get<double>(), 0.35);
  EXPECT_FALSE(j["errors"].contains("final"));
  EXPECT_TRUE(j["diagnosis"]["winner"].is_null());
  EXPECT_EQ(j["diagnosis"]["verdict"], f.R.verdict.text);
  EXPECT_EQ(j["diagnosis"]["not_applicable"], Json({"cohesion"}));
  EXPECT_EQ(j["parameters"]["base"]["contact.ss.mu"].get<double>(), 0.4);
  ASSERT_EQ(j["tests"].size(), 2u);
  EXPECT_EQ(j["tests"][0]["set"], "calibration");
  EXPECT_EQ(j["tests"][1]["set"], "validation");
  EXPECT_EQ(j["tests"][1]["e_dem"].get<double>(), 0.75);  // from the base model's evaluation
  EXPECT_EQ(j["runtime"]["simulations_cached"].get<long>(), 4);
  std::vector<std::string> keys;
  for (auto it = j.begin(); it != j.end(); ++it) keys.push_back(it.key());
  EXPECT_EQ(keys.front(), "tool");
  EXPECT_EQ(keys.back(), "runtime");
}

TEST(CalibLoopReport, MarkdownGivesTheErrorTableAndTheVerdict) {
  ReportFixture f;
  const std::string md = report_markdown(f.ctx(), f.R);
  EXPECT_NE(md.find("| start | 0.5000 | 0.6000 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| base | 0.2500 | 0.3500 |"), std::string::npos) << md;
  EXPECT_NE(md.find("**Verdict:** no effect is added: no candidate beats the noise."), std::string::npos);
  EXPECT_NE(md.find("Not applicable to this data: cohesion."), std::string::npos);
  EXPECT_NE(md.find("No candidate was confirmed and no null refit was run."), std::string::npos);
  EXPECT_NE(md.find("| contact.ss.mu | 0.5 | 0.4 | - |"), std::string::npos) << md;
}

TEST(CalibLoopReport, CsvFilesCarryMeasuredValuesOnlyWhenAllowed) {
  ReportFixture f;
  const std::string dir = (std::filesystem::temp_directory_path() / "dem_test_calib_loop_csv").string();
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  auto lines = [&](const std::string& file) {
    std::ifstream in(dir + "/" + file);
    std::vector<std::string> v;
    for (std::string l; std::getline(in, l);) v.push_back(l);
    return v;
  };
  f.c.report_measured = false;
  write_report_csv(f.ctx(), f.R, dir);
  std::vector<std::string> cv = lines("curves.csv");
  EXPECT_EQ(cv.front(), "test_id,set,model,quantity,x,simulated");
  EXPECT_EQ(cv.size(), 1u + 2 * 2 * 3 * 2);  // header + 2 sets x 2 models x 3 grid points x 2 quantities
  EXPECT_EQ(cv[1], "cal1,calibration,start,q_over_sigma3,1,1.1");
  const std::vector<std::string> rs = lines("residuals.csv");
  EXPECT_EQ(rs.size(), 1u + 4);
  EXPECT_EQ(rs.back().rfind("val1,validation,base,200,", 0), 0u) << rs.back();
  f.c.report_measured = true;
  write_report_csv(f.ctx(), f.R, dir);
  cv = lines("curves.csv");
  EXPECT_EQ(cv.front(), "test_id,set,model,quantity,x,measured,simulated");
  EXPECT_EQ(cv[1], "cal1,calibration,start,q_over_sigma3,1,1,1.1");
  std::filesystem::remove_all(dir);
}

TEST(CalibLoopVerdict, ThePairedGateIsTheImprovementAtFreshSeedsBeyondItsOwnScatter) {
  // J at three fresh seeds: the seeds scatter by 0.05 (shared by both models), the improvement by 0.002
  const std::vector<double> null = {0.30, 0.25, 0.35}, cand = {0.28, 0.232, 0.329};
  const PairedGain g = paired_gain(null, cand, 0.95);
  EXPECT_EQ(g.n, 3);
  const double m = (0.020 + 0.018 + 0.021) / 3;  // d = 0.020, 0.018, 0.021
  EXPECT_NEAR(g.mean, m, 1e-12);
  EXPECT_NEAR(g.sd, std::sqrt((std::pow(0.020 - m, 2) + std::pow(0.018 - m, 2) + std::pow(0.021 - m, 2)) / 2), 1e-12);
  EXPECT_NEAR(g.lower, g.mean - 2.919985580 * g.sd / std::sqrt(3.0), 1e-9);  // t(0.95, 2 dof)
  EXPECT_TRUE(g.resolved());
  EXPECT_FALSE(paired_gain({0.30}, {0.20}, 0.95).resolved()) << "one seed has no scatter to judge by";
  EXPECT_FALSE(paired_gain({0.30, 0.25}, {0.20, 0.27}, 0.95).resolved());
  EXPECT_THROW(paired_gain({0.3, 0.2}, {0.1}, 0.95), InputError);

  CalibConfig c;
  c.gate = "paired";
  c.noise_seeds = {2, 3, 4};
  std::vector<Candidate> cs = {confirmed("cohesion", -5.0, 0.20), confirmed("stiffening", 1.0, 0.19)};
  cs[0].paired = g;                                    // resolved, although its whitened gain is negative
  cs[1].paired = paired_gain({0.30, 0.25, 0.35}, {0.25, 0.27, 0.30}, 0.95);  // larger mean, not resolved
  // the null model's J (0.21) lies below the noise-only J (0.3): the noise gate adds nothing
  EXPECT_EQ(decide_verdict(cs, 0.21, 0.30, CalibConfig()).winner, -1);
  const Verdict v = decide_verdict(cs, 0.21, 0.30, c);
  EXPECT_EQ(v.winner, 0);
  EXPECT_NE(v.text.find("the residual points to 'cohesion'"), std::string::npos) << v.text;
  cs[0].J_conf = 0.22;  // raises J on the calibration seeds: not the winner
  const Verdict none = decide_verdict(cs, 0.21, 0.30, c);
  EXPECT_EQ(none.winner, -1);
  EXPECT_EQ(none.text.rfind("no effect is added (not resolved at this budget)", 0), 0u) << none.text;
  EXPECT_NE(none.text.find("raises J on the calibration seeds"), std::string::npos) << none.text;
  c.noise_seeds = {2};
  EXPECT_EQ(decide_verdict(cs, 0.21, 0.30, c).text.rfind("not resolvable at this budget", 0), 0u);
}

TEST(CalibLoopVerdict, WithoutAWinnerTheCandidatesTheseTestsCannotSeparateAreNamed) {
  // two base directions; the effect "a" lies in their span (absorbed), "b" half outside it
  NoiseModel noise;
  noise.n = 4;
  noise.n_eff = 4;
  noise.n_seeds = 2;
  noise.sd.assign(4, 0.1);
  const std::vector<std::vector<double>> Jb = {{1, 0, 0, 0}, {0, 1, 0, 0}};
  const std::vector<double> r0 = {0.01, 0.0, 0.0, 0.0};
  const ScreenResult sa = screen_effect(r0, Jb, {0.3, -0.2, 0, 0}, 0, 1, false, noise, 1, "aic");
  const ScreenResult sb = screen_effect(r0, Jb, {0.3, 0.0, 0.3, 0}, 0, 1, false, noise, 1, "aic");
  EXPECT_NEAR(sa.signal_ssr, (0.09 + 0.04) / 0.01, 1e-9);
  EXPECT_NEAR(sa.free_ssr, 0.0, 1e-9);
  EXPECT_NEAR(sb.free_ssr, 0.09 / 0.01, 1e-9);
  const Separability pa = separability(sa, 1.0, noise, 1, "aic");
  const Separability pb = separability(sb, 1.0, noise, 1, "aic");  // dchi2 = 9: above the penalty 2, not by 9
  const Separability pc = separability(sb, 2.0, noise, 1, "aic");  // dchi2 = 36
  EXPECT_EQ(pa.verdict, "not separable");
  EXPECT_NEAR(pb.share, 0.5, 1e-9);
  EXPECT_NEAR(pb.dchi2, 9.0, 1e-9);
  EXPECT_EQ(pb.verdict, "weakly separable");
  EXPECT_EQ(pc.verdict, "separable");

  std::vector<Candidate> cs = {confirmed("cohesion", -1.0, 0.31), confirmed("platen", -2.0, 0.32), confirmed("hertz", -3.0, 0.33)};
  cs[0].sep = pa;
  cs[1].sep = pb;
  cs[2].sep = pc;
  const Verdict v = decide_verdict(cs, 0.30, 0.10, CalibConfig());
  EXPECT_EQ(v.winner, -1);
  EXPECT_NE(v.text.find("no candidate beats the noise; from these tests not separable from the base parameters: cohesion; "
                        "weakly separable: platen"), std::string::npos) << v.text;
  cs[0].pen_conf = 5.0;
  cs[0].J_conf = 0.15;
  cs[0].sep = pc;
  const Verdict w = decide_verdict(cs, 0.30, 0.10, CalibConfig());
  EXPECT_EQ(w.winner, 0);
  EXPECT_EQ(w.text.find("separable"), std::string::npos) << "a named effect needs no note: " << w.text;
}
