// Unit tests of the closed-loop calibration library (issue 7): dataset reader (good and bad
// folders), objective, lab-state -> DEM-state mapping, effect registry, diagnosis, optimiser.
#include <gtest/gtest.h>

#include <algorithm>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "dem/calib/calib_config.hpp"
#include "dem/calib/calibrator.hpp"
#include "dem/calib/dataset.hpp"
#include "dem/calib/diagnosis.hpp"
#include "dem/calib/effects.hpp"
#include "dem/calib/objective.hpp"
#include "dem/calib/state_map.hpp"
#include "dem/config/config.hpp"
#include "dem/contact/contact_law.hpp"
#include "dem/contact/contact_parts.hpp"
#include "dem/particles/sample_generator.hpp"

using namespace dem;
using namespace dem::calib;
namespace fs = std::filesystem;

namespace {

const std::string kKfs = std::string(DEM_TEST_DATA) + "/kfs_wichtmann2016";

/// A scratch dataset folder, removed at the end of the test.
struct TmpDir {
  fs::path p;
  explicit TmpDir(const std::string& name) {
    p = fs::temp_directory_path() / ("dem_calib_unit_" + name + "_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()));
    fs::remove_all(p);
    fs::create_directories(p);
  }
  ~TmpDir() { fs::remove_all(p); }
  void write(const std::string& file, const std::string& text) const { std::ofstream(p / file) << text; }
  std::string str() const { return p.string(); }
};

const char* kGoodCurve = "eps1_pct,epsv_pct,q_kPa\n0,0,0\n1,0.2,100\n2,0.1,150\n3,-0.2,170\n";

/// The message of the DataError that reading `dir` raises ("" when none).
std::string read_error(const std::string& dir) {
  try {
    read_dataset(dir);
  } catch (const DataError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

// ---------------------------------------------------------------- dataset reader

TEST(CalibDataset, ReadsKfsAsShipped) {
  const Dataset ds = read_dataset(kKfs);
  ASSERT_EQ(ds.tests.size(), 15u);
  const LabTest& t = ds.test("TMD12");
  EXPECT_EQ(t.type, TestType::TC);
  EXPECT_DOUBLE_EQ(t.sigma3_kPa, 100.0);
  ASSERT_TRUE(t.Dr0_pct.has_value());
  EXPECT_DOUBLE_EQ(*t.Dr0_pct, 62.9);
  EXPECT_DOUBLE_EQ(*ds.relative_density_pct(t), 62.9);
  EXPECT_DOUBLE_EQ(*ds.index_value("e_max"), 1.054);
  EXPECT_DOUBLE_EQ(*ds.index_value("e_min"), 0.677);
  EXPECT_EQ(t.eps1_pct.size(), 477u);  // 479 data rows, two repeat an earlier strain (dropped)
  for (const auto& lt : ds.tests)
    for (std::size_t i = 1; i < lt.eps1_pct.size(); ++i) ASSERT_GT(lt.eps1_pct[i], lt.eps1_pct[i - 1]) << lt.id;
  // the same content gives the same fingerprint
  EXPECT_EQ(ds.fingerprint(), read_dataset(kKfs).fingerprint());
  // ... and the one of the committed KFS reports (results/calibration/kfs*/report.json): an optional
  // column added to the format (strain rate, H/D) must not rename a dataset that does not use it
  EXPECT_EQ(ds.fingerprint(), "f3bb61c13f757d66");
}

TEST(CalibDataset, DrFromVoidRatioAndIndexProperties) {
  TmpDir d("dr");
  d.write("tests.csv", "test_id,file,nominal_sigma3_kPa,e0\nA,a.csv,100,0.8\n");
  d.write("a.csv", kGoodCurve);
  d.write("index_properties.csv", "property,symbol,value,unit\nmax,e_max,1.0,-\nmin,e_min,0.6,-\n");
  const Dataset ds = read_dataset(d.str());
  EXPECT_NEAR(*ds.relative_density_pct(ds.tests[0]), 50.0, 1e-12);
}

TEST(CalibDataset, UnitsFromColumnSuffix) {
  TmpDir d("units");
  d.write("tests.csv", "test_id,file,nominal_sigma3_MPa,Dr0_pct,b,test_type\nA,a.csv,0.2,70,0.5,TTX\n");
  d.write("a.csv", "eps1_frac,epsv_frac,q_MPa\n0,0,0\n0.01,0.002,0.1\n0.02,0.001,0.15\n");
  const Dataset ds = read_dataset(d.str());
  const LabTest& t = ds.tests[0];
  EXPECT_DOUBLE_EQ(t.sigma3_kPa, 200.0);
  EXPECT_EQ(t.type, TestType::TTX);
  EXPECT_DOUBLE_EQ(t.b, 0.5);
  EXPECT_DOUBLE_EQ(t.eps1_pct[1], 1.0);
  EXPECT_DOUBLE_EQ(t.epsv_pct[1], 0.2);
  EXPECT_DOUBLE_EQ(t.q_kPa[2], 150.0);
}

TEST(CalibDataset, IsotropicTestsAndRubberByVolume) {
  TmpDir d("iso");
  d.write("tests.csv", "test_id,file,nominal_sigma3_kPa,rubber_volume_pct,test_type\nR20,r.csv,25,20,ISO\n");  // no e0 column
  d.write("r.csv", "p_kPa,void_ratio\n25,0.75\n50,0.74\n40,0.745\n100,0.72\n200,0.70\n");
  const Dataset ds = read_dataset(d.str());
  const LabTest& t = ds.tests[0];
  EXPECT_EQ(t.type, TestType::ISO);
  EXPECT_DOUBLE_EQ(*t.e0, 0.75);  // from the curve when the manifest gives no density
  // 20 % by volume with the DEM's densities 2620 / 1330 kg/m^3
  EXPECT_NEAR(t.rubber_pct, 100.0 * 0.2 * 1330 / (0.2 * 1330 + 0.8 * 2620), 1e-9);
  std::vector<double> pe, ee;
  loading_envelope(t.p_kPa, t.void_ratio, pe, ee);
  EXPECT_EQ(pe, (std::vector<double>{25, 50, 100, 200}));  // the unloading point 40 is dropped
}

TEST(CalibDataset, StrainRateAndSlendernessColumns) {
  TmpDir d("rate_hd");
  d.write("tests.csv",
          "test_id,file,nominal_sigma3_kPa,Dr0_pct,strain_rate_pct_per_s,H_over_D\n"
          "A,a.csv,100,60,0.002,1.0\nB,a.csv,100,60,,\n");
  d.write("a.csv", kGoodCurve);
  const Dataset ds = read_dataset(d.str());
  ASSERT_EQ(ds.tests.size(), 2u);
  EXPECT_NEAR(*ds.tests[0].strain_rate_pct_per_min, 0.12, 1e-12);  // 0.002 %/s = 0.12 %/min
  EXPECT_DOUBLE_EQ(*ds.tests[0].h_over_d, 1.0);
  EXPECT_FALSE(ds.tests[1].strain_rate_pct_per_min.has_value());  // a blank cell: not given
  EXPECT_FALSE(ds.tests[1].h_over_d.has_value());
  // the columns enter the fingerprint (a cached result must not serve another rate)
  TmpDir d2("rate_hd2");
  d2.write("tests.csv",
           "test_id,file,nominal_sigma3_kPa,Dr0_pct,strain_rate_pct_per_min,H_over_D\n"
           "A,a.csv,100,60,0.12,2.0\nB,a.csv,100,60,,\n");
  d2.write("a.csv", kGoodCurve);
  EXPECT_NE(read_dataset(d2.str()).fingerprint(), ds.fingerprint());
  auto bad = [](const char* name, const std::string& header, const std::string& cell) {
    TmpDir b(name);
    b.write("tests.csv", "test_id,file,nominal_sigma3_kPa,Dr0_pct," + header + "\nA,a.csv,100,60," + cell + "\n");
    b.write("a.csv", kGoodCurve);
    return read_error(b.str());
  };
  std::string e = bad("rate_unit", "strain_rate_mm_per_min", "1");
  EXPECT_NE(e.find("unit 'mm_per_min'"), std::string::npos) << e;
  EXPECT_NE(e.find("pct_per_min"), std::string::npos) << e;
  e = bad("rate_nounit", "strain_rate", "1");
  EXPECT_NE(e.find("has no unit"), std::string::npos) << e;
  e = bad("rate_neg", "strain_rate_pct_per_min", "-0.1");
  EXPECT_NE(e.find("tests.csv line 2, column 'strain_rate_pct_per_min'"), std::string::npos) << e;
  EXPECT_NE(e.find("positive"), std::string::npos) << e;
  e = bad("hd_big", "H_over_D", "20");
  EXPECT_NE(e.find("tests.csv line 2, column 'H_over_D'"), std::string::npos) << e;
  e = bad("hd_nan", "H_over_D", "nan");
  EXPECT_NE(e.find("column 'H_over_D'"), std::string::npos) << e;
}

TEST(CalibDataset, ManifestOutsideTheFolder) {
  TmpDir data("ext_data"), man("ext_manifest");
  data.write("a.csv", kGoodCurve);
  man.write("tests.csv", "test_id,file,nominal_sigma3_kPa,Dr0_pct\nA,a.csv,100,60\n");
  const Dataset ds = read_dataset(data.str(), (man.p / "tests.csv").string());
  ASSERT_EQ(ds.tests.size(), 1u);
  EXPECT_EQ(ds.tests[0].path, (data.p / "a.csv").string());
}

TEST(CalibDataset, BadFoldersNameFileRowAndColumn) {
  {  // a missing column in a test file
    TmpDir d("missing_col");
    d.write("tests.csv", "test_id,file,nominal_sigma3_kPa,Dr0_pct\nA,a.csv,100,60\n");
    d.write("a.csv", "eps1_pct,q_kPa\n0,0\n1,100\n2,150\n");
    const std::string e = read_error(d.str());
    EXPECT_NE(e.find("a.csv"), std::string::npos) << e;
    EXPECT_NE(e.find("missing column 'epsv_pct'"), std::string::npos) << e;
  }
  {  // a unit it cannot read
    TmpDir d("bad_unit");
    d.write("tests.csv", "test_id,file,nominal_sigma3_kPa,Dr0_pct\nA,a.csv,100,60\n");
    d.write("a.csv", "eps1_pct,epsv_pct,q_psi\n0,0,0\n1,0.1,100\n2,0.2,150\n");
    const std::string e = read_error(d.str());
    EXPECT_NE(e.find("a.csv"), std::string::npos) << e;
    EXPECT_NE(e.find("'q_psi'"), std::string::npos) << e;
    EXPECT_NE(e.find("unit 'psi'"), std::string::npos) << e;
  }
  {  // an absent test file
    TmpDir d("absent");
    d.write("tests.csv", "test_id,file,nominal_sigma3_kPa,Dr0_pct\nA,a.csv,100,60\nB,nothere.csv,100,60\n");
    d.write("a.csv", kGoodCurve);
    const std::string e = read_error(d.str());
    EXPECT_NE(e.find("tests.csv line 3, column 'file'"), std::string::npos) << e;
    EXPECT_NE(e.find("nothere.csv"), std::string::npos) << e;
  }
  {  // NaN in a curve
    TmpDir d("nan");
    d.write("tests.csv", "test_id,file,nominal_sigma3_kPa,Dr0_pct\nA,a.csv,100,60\n");
    d.write("a.csv", "eps1_pct,epsv_pct,q_kPa\n0,0,0\n1,nan,100\n2,0.2,150\n");
    const std::string e = read_error(d.str());
    EXPECT_NE(e.find("a.csv line 3, column 'epsv_pct'"), std::string::npos) << e;
    EXPECT_NE(e.find("NaN"), std::string::npos) << e;
  }
  {  // strain that does not increase
    TmpDir d("backwards");
    d.write("tests.csv", "test_id,file,nominal_sigma3_kPa,Dr0_pct\nA,a.csv,100,60\n");
    d.write("a.csv", "eps1_pct,epsv_pct,q_kPa\n0,0,0\n1,0.1,100\n2,0.2,150\n1.5,0.2,150\n3,0.1,160\n");
    const std::string e = read_error(d.str());
    EXPECT_NE(e.find("a.csv line 5, column 'eps1_pct'"), std::string::npos) << e;
    EXPECT_NE(e.find("must increase"), std::string::npos) << e;
  }
  {  // a manifest without density
    TmpDir d("nodensity");
    d.write("tests.csv", "test_id,file,nominal_sigma3_kPa\nA,a.csv,100\n");
    d.write("a.csv", kGoodCurve);
    const std::string e = read_error(d.str());
    EXPECT_NE(e.find("'e0' or 'Dr0_pct'"), std::string::npos) << e;
  }
  {  // a non-number in the manifest
    TmpDir d("badnum");
    d.write("tests.csv", "test_id,file,nominal_sigma3_kPa,Dr0_pct\nA,a.csv,hundred,60\n");
    d.write("a.csv", kGoodCurve);
    const std::string e = read_error(d.str());
    EXPECT_NE(e.find("tests.csv line 2, column 'nominal_sigma3_kPa'"), std::string::npos) << e;
  }
  {  // no tests.csv at all
    TmpDir d("nomanifest");
    d.write("a.csv", kGoodCurve);
    EXPECT_NE(read_error(d.str()).find("no tests.csv"), std::string::npos);
  }
}

TEST(CalibDataset, SmallStrainJitterIsDroppedNotAnError) {
  TmpDir d("jitter");
  d.write("tests.csv", "test_id,file,nominal_sigma3_kPa,Dr0_pct\nA,a.csv,100,60\n");
  d.write("a.csv", "eps1_pct,epsv_pct,q_kPa\n0,0,0\n1,0.1,100\n0.95,0.1,101\n2,0.2,150\n");
  const Dataset ds = read_dataset(d.str());
  EXPECT_EQ(ds.tests[0].eps1_pct, (std::vector<double>{0, 1, 2}));
}

// ---------------------------------------------------------------- objective

TEST(CalibObjective, InterpolationHoldsEnds) {
  const std::vector<double> x = {0, 1, 3}, y = {0, 10, 30};
  EXPECT_DOUBLE_EQ(interp(x, y, 0.5), 5.0);
  EXPECT_DOUBLE_EQ(interp(x, y, 2.0), 20.0);
  EXPECT_DOUBLE_EQ(interp(x, y, -1.0), 0.0);
  EXPECT_DOUBLE_EQ(interp(x, y, 9.0), 30.0);
}

TEST(CalibObjective, MeanCurvesAverageEachGroupOnItsFirstMembersGrid) {
  auto shear = [](std::vector<double> x, std::vector<double> y1, std::vector<double> y2, double e) {
    SimResult r;
    r.ok = true;
    r.x = std::move(x);
    r.y1 = std::move(y1);
    r.y2 = std::move(y2);
    r.e_iso = e;
    return r;
  };
  // group 1: two specimens on different strain grids (the second a line y1 = x, y2 = 2x)
  const SimResult a = shear({0.0, 1.0, 2.0}, {0.0, 1.0, 4.0}, {0.0, 0.0, 0.0}, 0.60);
  const SimResult b = shear({0.0, 0.5, 1.5, 2.5}, {0.0, 0.5, 1.5, 2.5}, {0.0, 1.0, 3.0, 5.0}, 0.70);
  // group 2: a specimen that ends early is held at its last value
  const SimResult c = shear({0.0, 1.0, 2.0}, {1.0, 1.0, 1.0}, {2.0, 2.0, 2.0}, 0.50);
  const SimResult d = shear({0.0, 1.0}, {3.0, 5.0}, {0.0, 4.0}, 0.50);
  const std::vector<SimResult> m = mean_curves({a, b, c, d}, 2);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0].x, a.x);
  EXPECT_DOUBLE_EQ(m[0].y1[1], (1.0 + 1.0) / 2);
  EXPECT_DOUBLE_EQ(m[0].y1[2], (4.0 + 2.0) / 2);
  EXPECT_DOUBLE_EQ(m[0].y2[2], (0.0 + 4.0) / 2);
  EXPECT_DOUBLE_EQ(m[0].e_iso, 0.65);
  EXPECT_DOUBLE_EQ(m[1].y1[2], (1.0 + 5.0) / 2);
  EXPECT_DOUBLE_EQ(m[1].y2[1], (2.0 + 4.0) / 2);
  // one specimen per test returns the input; a count that is not a multiple of the group fails
  EXPECT_EQ(mean_curves({a, b}, 1)[1].x, b.x);
  EXPECT_THROW(mean_curves({a, b, c}, 2), std::invalid_argument);
  SimResult bad = b;
  bad.ok = false;
  EXPECT_THROW(mean_curves({a, bad}, 2), std::invalid_argument);
}

TEST(CalibObjective, GridTargetAndNormalisedRmse) {
  LabTest t;
  t.id = "A";
  t.type = TestType::TC;
  t.sigma3_kPa = 100;
  t.eps1_pct = {0, 5, 10};
  t.q_kPa = {0, 200, 300};
  t.epsv_pct = {0, -1, -2};
  CalibConfig c;
  c.eps1_min_pct = 1;
  c.eps1_max_pct = 8;
  c.eps1_step_pct = 1;
  c.w_q = 1;
  c.w_v = 3;
  const TestTarget tt = make_target(t, c);
  ASSERT_EQ(tt.grid.size(), 8u);  // 1 .. 8 %
  EXPECT_DOUBLE_EQ(tt.meas1[4], 2.0);  // q/sigma3 at 5 %
  EXPECT_DOUBLE_EQ(tt.meas2[4], -1.0);
  const Scales s = make_scales({tt});
  EXPECT_GT(s.q, 0.1);
  // a simulation equal to the measurement has zero error ...
  SimResult sim;
  sim.ok = true;
  sim.x = {0, 5, 10};
  sim.y1 = {0, 2, 3};
  sim.y2 = {0, -1, -2};
  TestResidual r = residual(tt, {&sim}, s, c);
  EXPECT_NEAR(r.err, 0.0, 1e-12);
  // ... and a constant offset d in q/sigma3 and e in eps_v gives sqrt((w_q (d/S_q)^2 + w_v (e/S_v)^2)/(w_q + w_v))
  sim.y1 = {0.1, 2.1, 3.1};
  sim.y2 = {0.5, -0.5, -1.5};
  r = residual(tt, {&sim}, s, c);
  const double expect = std::sqrt((1 * std::pow(0.1 / s.q, 2) + 3 * std::pow(0.5 / s.v, 2)) / 4);
  EXPECT_NEAR(r.err, expect, 1e-12);
  EXPECT_NEAR(r.bias1, 0.1 / s.q, 1e-12);
  // the stacked vector's squared norm is J^2
  const std::vector<TestResidual> rs = {r, r};
  double n2 = 0;
  for (double v : stacked(rs, c)) n2 += v * v;
  EXPECT_NEAR(std::sqrt(n2), objective(rs), 1e-12);
  EXPECT_NEAR(objective(rs), expect, 1e-12);
  // a failed simulation is a finite penalty
  SimResult bad;
  bad.ok = false;
  r = residual(tt, {&bad}, s, c);
  EXPECT_TRUE(r.failed);
  EXPECT_NEAR(r.err, 3.0, 1e-12);
}

TEST(CalibObjective, IsotropicTargetIsVolumetricStrainFromTheFirstGridPoint) {
  LabTest t;
  t.type = TestType::ISO;
  t.sigma3_kPa = 25;
  t.p_kPa = {25, 100, 400};
  t.void_ratio = {0.8, 0.7, 0.6};
  CalibConfig c;
  c.iso_points = 3;
  const TestTarget tt = make_target(t, c);
  ASSERT_EQ(tt.grid.size(), 3u);
  EXPECT_NEAR(tt.grid[0], 25, 1e-9);
  EXPECT_NEAR(tt.grid[1], 100, 1e-9);  // log-spaced
  EXPECT_NEAR(tt.meas1[0], 0.0, 1e-12);
  EXPECT_NEAR(tt.meas1[2], 100.0 * 0.2 / 1.8, 1e-9);
}

// ---------------------------------------------------------------- lab state -> DEM state

TEST(CalibStateMap, RelativeDensityAndPreparationFriction) {
  const std::vector<double> mu = {0.0, 0.01, 0.1, 1.0};
  const std::vector<double> e = {0.55, 0.60, 0.58, 0.70};  // seed noise: 0.58 < 0.60
  const DensityTable t = DensityTable::from_measurements(0, 100, mu, e);
  EXPECT_DOUBLE_EQ(t.e_min(), 0.55);
  EXPECT_DOUBLE_EQ(t.e_max(), 0.70);
  EXPECT_EQ(t.e, (std::vector<double>{0.55, 0.60, 0.60, 0.70}));  // made monotone
  bool cl = true;
  EXPECT_DOUBLE_EQ(t.mu_for(100.0, cl), 0.0);  // Dr 100 % = e_min = frictionless
  EXPECT_FALSE(cl);
  EXPECT_DOUBLE_EQ(t.mu_for(0.0, cl), 1.0);  // Dr 0 % = e_max
  EXPECT_FALSE(cl);
  // Dr of the table's point (mu = 0.01, e = 0.60) maps back onto mu = 0.01
  const double Dr = t.Dr_of(0.60);
  EXPECT_NEAR(Dr, 100.0 * (0.70 - 0.60) / 0.15, 1e-12);
  EXPECT_NEAR(t.mu_for(Dr, cl), 0.01, 1e-12);
  // in between: interpolated in log(mu + 0.002), inside the bracket
  const double m = t.mu_for(50.0, cl);  // e = 0.625, between 0.60 (mu 0.1) and 0.70 (mu 1)
  EXPECT_GT(m, 0.1);
  EXPECT_LT(m, 1.0);
  // outside the DEM range: the end of the table, flagged
  EXPECT_DOUBLE_EQ(t.mu_for(150.0, cl), 0.0);
  EXPECT_TRUE(cl);
}

TEST(CalibStateMap, RateRatiosAndSlendernessBoxes) {
  using O = std::optional<double>;
  // no rate anywhere: every test at the configured inertial number
  EXPECT_EQ(rate_factors({O(), O()}, 0), (std::vector<double>{1, 1}));
  // reference = the slowest rate; a test without a rate runs at the reference
  EXPECT_EQ(rate_factors({O(0.5), O(0.1), O()}, 0), (std::vector<double>{5, 1, 1}));
  // an explicit reference
  EXPECT_EQ(rate_factors({O(0.5), O(0.1)}, 0.25), (std::vector<double>{2, 0.4}));
  EXPECT_EQ(rate_reference({O(0.5), O(0.1), O()}, 0), 0.1);
  EXPECT_EQ(rate_reference({O(), O()}, 0.25), 0);
  // H/D: lateral size kept, axial length H/D x the mean lateral size
  EXPECT_EQ(box_for_slenderness({80.0, 39.1, 39.1}, 1.0), (std::vector<double>{39.1, 39.1, 39.1}));
  EXPECT_EQ(box_for_slenderness({80.0, 30.0, 40.0}, 2.0), (std::vector<double>{70.0, 30.0, 40.0}));
}

TEST(CalibStateMap, FlatTableIsAnError) {
  EXPECT_THROW(DensityTable::from_measurements(0, 100, {0.0, 1.0}, {0.6, 0.6}), InputError);
  EXPECT_THROW(DensityTable::from_measurements(0, 100, {0.5, 0.1}, {0.6, 0.7}), InputError);
}

// ---------------------------------------------------------------- effect registry

TEST(CalibEffects, EverySpecCandidateIsRegisteredOffByDefault) {
  const Config defaults;
  for (const char* n : {"hertz", "platen", "viscous", "stiffening", "cohesion", "assembly"}) {
    const Effect& e = find_effect(n);
    ASSERT_FALSE(e.params.empty()) << n;
    for (const auto& k : e.keys()) {
      bool known = false;
      for (const auto& sk : config_schema()) known |= sk.key == k;
      EXPECT_TRUE(known) << n << ": key " << k;
    }
    // the "off" value reproduces the solver's defaults on the effect's keys
    Config c;
    EffectContext ctx;
    ctx.has_rubber = true;
    std::vector<double> off;
    for (const auto& p : e.params) off.push_back(p.off);
    e.apply(c, off, ctx);
    EXPECT_EQ(c.non_defaults(), defaults.non_defaults()) << n;
    for (const auto& p : e.params) {
      EXPECT_LE(p.lo, p.off);
      EXPECT_GE(p.hi, p.probe);
      EXPECT_NE(p.probe, p.off) << n << ": the screening probe must switch the effect on";
    }
  }
  EXPECT_THROW(find_effect("magic"), InputError);
}

TEST(CalibEffects, EachContactEffectSwitchesItsOwnSubModelOn) {
  // the effect's mapping (its config keys) reaches the sub-model it names as its law: off, no
  // contact type uses it; at the screening probe, some contact type does
  for (const Effect* e : effect_registry()) {
    if (e->kind != EffectKind::Contact) {
      EXPECT_TRUE(e->law.empty()) << e->name;
      continue;
    }
    const auto part = std::find_if(kContactParts.begin(), kContactParts.end(),
                                   [&](const ContactPart& p) { return p.name == e->law; });
    ASSERT_NE(part, kContactParts.end()) << e->name << ": law '" << e->law << "' is not a sub-model of the contact law";
    EffectContext ctx;
    ctx.has_rubber = true;
    auto used_in = [&](const std::vector<double>& v) {
      Config c;
      c.set("sample.rubber_content_pct", 30.0);
      e->apply(c, v, ctx);
      const ContactTable t = ContactTable::from_config(c);
      return std::any_of(t.type.begin(), t.type.end(), [&](const ContactParams& q) { return part->used(q); });
    };
    std::vector<double> off, probe;
    for (const auto& p : e->params) {
      off.push_back(p.off);
      probe.push_back(p.probe);
    }
    EXPECT_FALSE(used_in(off)) << e->name;
    EXPECT_TRUE(used_in(probe)) << e->name << " does not switch on its law '" << e->law << "'";
  }
}

TEST(CalibEffects, ParametersMapOntoConfigKeys) {
  EffectContext ctx;
  ctx.sigma_ref_kPa = 100;
  ctx.has_rubber = true;
  Config c;
  find_effect("platen").apply(c, {0.4}, ctx);
  EXPECT_DOUBLE_EQ(c.get_real("effects.platen.mu"), 0.4);
  find_effect("viscous").apply(c, {0.2}, ctx);
  EXPECT_DOUBLE_EQ(c.get_real("contact.rr.beta_s"), 0.2);
  find_effect("cohesion").apply(c, {0.5}, ctx);
  const double d50 = Psd(c.get_table("sample.sand_psd"), "sand").quantile(0.5);
  EXPECT_NEAR(c.get_real("effects.cohesion.F"), 0.5 * 100e3 * d50 * d50, 1e-15);
  find_effect("stiffening").apply(c, {1.0}, ctx);
  EXPECT_GT(c.get_real("effects.stiffening.c"), 0.0);
  EXPECT_THROW(find_effect("platen").apply(c, {0.1, 0.2}, ctx), InputError);
}

TEST(CalibEffects, TheAssemblyIsAStateEffectThatKeepsTheParticleCount) {
  // loose assembly (effects.hpp): generation porosity n + dn with the box scaled so that the
  // particle count of the base protocol is kept, and the preparation friction acting while the
  // grains grow (rearrange.mu/mu_r <- isotropic.mu_ss/mu_r_ss)
  const Effect& e = find_effect("assembly");
  EXPECT_EQ(e.kind, EffectKind::State);
  EXPECT_STREQ(effect_kind_name(e.kind), "state");
  EXPECT_EQ(find_effect("platen").kind, EffectKind::Boundary);
  EXPECT_EQ(find_effect("cohesion").kind, EffectKind::Contact);
  EffectContext ctx;
  ctx.has_shear = true;
  EXPECT_TRUE(e.applicable(ctx));
  ctx.has_shear = false;
  EXPECT_FALSE(e.applicable(ctx));
  for (double rc : {0.0, 30.0}) {
    Config base;
    base.set("sample.scale", 0.3);
    base.set("sample.rubber_content_pct", rc);
    base.set("isotropic.mu_ss", 0.3);
    base.set("isotropic.mu_rs", 0.2);
    base.set("isotropic.mu_r_ss", 0.5);
    Config c = base;
    e.apply(c, {0.15}, ctx);
    const double n0 = porosity_for_rc(base.get_table("sample.porosity_table"), rc);
    EXPECT_NEAR(porosity_for_rc(c.get_table("sample.porosity_table"), rc), n0 + 0.15, 1e-12) << rc;
    EXPECT_NEAR(c.get_real("sample.scale"), 0.3 * std::cbrt((1 - n0) / (1 - n0 - 0.15)), 1e-12) << rc;
    EXPECT_DOUBLE_EQ(c.get_real("rearrange.mu"), 0.2);  // the smaller of mu_ss, mu_rs
    EXPECT_DOUBLE_EQ(c.get_real("rearrange.mu_r"), 0.5);
    const Sample a = draw_sizes(SampleSpec::from_config(base)), b = draw_sizes(SampleSpec::from_config(c));
    // the solid volume drawn is the same to within one grain, so the counts agree to a few grains
    EXPECT_NEAR(static_cast<double>(b.n_sand), static_cast<double>(a.n_sand), 2.0 + 0.01 * a.n_sand) << rc;
    EXPECT_NEAR(static_cast<double>(b.n_rubber), static_cast<double>(a.n_rubber), 2.0 + 0.01 * a.n_rubber) << rc;
    // mu_r_ss = -1 (Table 2's value) is resolved to contact.ss.mu_r
    Config d = base;
    d.set("isotropic.mu_r_ss", -1.0);
    e.apply(d, {0.1}, ctx);
    EXPECT_DOUBLE_EQ(d.get_real("rearrange.mu_r"), d.get_real("contact.ss.mu_r"));
  }
  Config bad;
  bad.set("sample.porosity_table", Table2D{{0.0, 0.75}});
  EXPECT_THROW(e.apply(bad, {0.2}, ctx), InputError);  // n + dn must stay below 0.9
}

TEST(CalibEffects, AnEffectRefittedToItsOffValueIsTheBaseModel) {
  const auto& coh = find_effect("cohesion").params;  // off 0, range 0..2
  EXPECT_TRUE(effect_is_off({0.0}, coh));
  EXPECT_TRUE(effect_is_off({1e-12}, coh));
  EXPECT_FALSE(effect_is_off({1e-6}, coh));
  EXPECT_FALSE(effect_is_off({0.58}, coh));
  const auto& hertz = find_effect("hertz").params;  // a switch: off 0, on 1
  EXPECT_TRUE(effect_is_off({0.0}, hertz));
  EXPECT_FALSE(effect_is_off({1.0}, hertz));
  EXPECT_FALSE(effect_is_off({std::nan("")}, coh));
  EXPECT_THROW(effect_is_off({0.0, 0.0}, coh), InputError);
}

TEST(CalibEffects, HertzMatchedToTheLinearStiffnessAtTheReferenceForce) {
  // the matched Hertz contact has tangent stiffness = linear kn at F = sigma d^2 (law of contact_law.hpp)
  Config c;
  EffectContext ctx;
  ctx.sigma_ref_kPa = 100;
  find_effect("hertz").apply(c, {1.0}, ctx);
  EXPECT_TRUE(c.get_bool("effects.hertz.enabled"));
  const ContactTable t = ContactTable::from_config(c);
  const ContactParams& p = t[ContactType::SandSand];
  const double d = Psd(c.get_table("sample.sand_psd"), "sand").quantile(0.5), R = d / 2;
  const double kn_lin = linear_kn(c.get_real("contact.ss.E_star"), R, 2 * R);
  const double F = 100e3 * d * d;
  // g at which the Hertz force is F, then the tangent stiffness there
  const double g = std::pow(3.0 * F / (4.0 * p.hz_E_eff * std::sqrt(R / 2)), 2.0 / 3.0);
  ContactGeom geo{Vec3(1, 0, 0), g, R, 2 * R, R / 2, 1e-6};
  ContactHistory h;
  const ContactOutput o = contact_law<true>(p, geo, ContactKinematics{Vec3::Zero(), Vec3::Zero()}, 1e-7, h);
  EXPECT_NEAR(o.Fn, F, 1e-9 * F);
  EXPECT_NEAR(o.kn, kn_lin, 1e-9 * kn_lin);
}

TEST(CalibEffects, StiffeningAndCohesionLawsAsInSpec8) {
  ContactParams p;
  p.E_star = 1e6;
  const double R = 2e-3, g = 1e-4;
  ContactGeom geo{Vec3(1, 0, 0), g, R, 2 * R, R / 2, 1e-5};
  ContactKinematics k{Vec3::Zero(), Vec3::Zero()};
  ContactHistory h;
  const double kn = linear_kn(p.E_star, R, 2 * R);
  EXPECT_NEAR(contact_law<true>(p, geo, k, 1e-7, h).Fn, kn * g, 1e-12);
  p.stiff_c = 3.0;
  p.stiff_m = 2.0;
  EXPECT_NEAR(contact_law<true>(p, geo, k, 1e-7, h).Fn, kn * g * (1 + 3.0 * std::pow(g / (R / 2), 2)), 1e-12);
  // cohesion: a contact in tension holds down to -Fc
  ContactParams q;
  q.E_star = 1e6;
  q.cohesion_F = 0.01;
  geo.g = -1e-9;
  EXPECT_TRUE(contact_active(q, geo, true));
  EXPECT_FALSE(contact_active(q, geo, false));
  geo.g = -1.0;
  EXPECT_FALSE(contact_active(q, geo, true));
}

// ---------------------------------------------------------------- diagnosis and optimiser

TEST(CalibDiagnosis, WinnerBeatsTheNoiseLowersJAndUsesItsEffect) {
  // {confirmed, at_off, penalised, J}; null model J 0.10, noise-only J 0.05, no materiality limit
  const ConfirmedCandidate good{true, false, 20.0, 0.06}, better{true, false, 40.0, 0.07};
  EXPECT_EQ(select_winner({good}, 0.10, 0.05, 0.0), 0);
  EXPECT_EQ(select_winner({good, better}, 0.10, 0.05, 0.0), 1);               // the largest penalised gain
  EXPECT_EQ(select_winner({good, {true, true, 90.0, 0.05}}, 0.10, 0.05, 0.0), 0);  // effect off: a base point
  EXPECT_EQ(select_winner({{true, false, 90.0, 0.11}}, 0.10, 0.05, 0.0), -1);  // raises J
  EXPECT_EQ(select_winner({{true, false, -1.0, 0.06}}, 0.10, 0.05, 0.0), -1);  // does not beat the noise
  EXPECT_EQ(select_winner({{false, false, 90.0, 0.01}}, 0.10, 0.05, 0.0), -1); // never refitted
  EXPECT_EQ(select_winner({good, better}, 0.05, 0.05, 0.0), -1);               // base already within the noise
  EXPECT_EQ(select_winner({good, better}, 0.075, 0.090, 0.0), -1);             // (the larger stiffening study)
  EXPECT_EQ(select_winner({}, 0.10, 0.05, 0.0), -1);
}

TEST(CalibDiagnosis, WinnerExplainsAShareOfTheResidualBeyondTheNoise) {
  // systematic residual J_null^2 - J_noise^2 = 0.01 - 0.0025 = 0.0075
  EXPECT_NEAR(explained_share(0.05, 0.10, 0.05), 1.0, 1e-12);   // down to the noise: all of it
  EXPECT_NEAR(explained_share(0.10, 0.10, 0.05), 0.0, 1e-12);
  EXPECT_NEAR(explained_share(0.085, 0.10, 0.05), (0.01 - 0.085 * 0.085) / 0.0075, 1e-12);
  EXPECT_EQ(explained_share(0.04, 0.05, 0.06), 0.0);  // no systematic residual
  // KFS with remap: null 0.5641, platen 0.5501, noise-only 0.0767 -> 5 %: not the missing effect
  const double kfs = explained_share(0.5501, 0.5641, 0.0767);
  EXPECT_NEAR(kfs, 0.05, 0.005);
  EXPECT_EQ(select_winner({{true, false, 50.5, 0.5501}}, 0.5641, 0.0767, 0.25), -1);
  EXPECT_EQ(select_winner({{true, false, 50.5, 0.5501}}, 0.5641, 0.0767, 0.0), 0);
  // the larger viscous study: null 0.0498, viscous 0.0299, noise-only 0.0294 -> 98 %
  EXPECT_EQ(select_winner({{true, false, 12.1, 0.0299}}, 0.0498, 0.0294, 0.25), 0);
  // a high score with a small share (13 %) is passed over for the one that explains the residual (85 %)
  EXPECT_EQ(select_winner({{true, false, 60.0, 0.095}, {true, false, 5.0, 0.06}}, 0.10, 0.05, 0.25), 1);
}

TEST(CalibDiagnosis, ScreeningFindsTheEffectBeyondTheBaseDirections) {
  // residual = base direction + 0.7 x effect direction + noise: a base refit removes the first, the
  // effect explains the rest; an effect parallel to the base direction explains nothing extra.
  const int n = 60;
  std::mt19937 g(3);
  std::normal_distribution<double> nd(0, 1);
  std::vector<double> jb(n), se(n), par(n), r0(n);
  for (int i = 0; i < n; ++i) {
    const double x = i / double(n - 1);
    jb[i] = 1.0;           // offset (a base parameter)
    se[i] = x * x - 0.33;  // curvature (the effect)
    par[i] = 2.0;          // parallel to the base direction
    r0[i] = 0.5 * jb[i] - 0.7 * se[i] + 0.01 * nd(g);
  }
  std::vector<std::vector<double>> per_seed(3, r0);
  for (auto& v : per_seed)
    for (auto& x : v) x += 0.01 * nd(g);
  std::vector<int> blocks(n, 0);
  const NoiseModel noise = estimate_noise(per_seed, blocks, 1);
  EXPECT_EQ(noise.n, n);
  EXPECT_GT(noise.block_sd[0], 0.003);
  EXPECT_LT(noise.block_sd[0], 0.03);
  const ScreenResult s = screen_effect(r0, {jb}, se, 0.0, 5.0, false, noise, 1, "aic");
  EXPECT_NEAR(s.delta_e, 0.7, 0.05);
  EXPECT_GT(s.frac_explained, 0.95);
  EXPECT_GT(s.penalised, 0.0);
  const ScreenResult sp = screen_effect(r0, {jb}, par, 0.0, 5.0, false, noise, 1, "aic");
  EXPECT_LT(sp.frac_explained, 1e-6);
  EXPECT_LT(sp.penalised, 0.0);
  // the wrong sign: an effect that can only add curvature the residual does not want
  std::vector<double> neg(se);
  for (auto& x : neg) x = -x;
  const ScreenResult sw = screen_effect(r0, {jb}, neg, 0.0, 5.0, false, noise, 1, "aic");
  EXPECT_TRUE(sw.wrong_sign);
  EXPECT_NEAR(sw.gain, 0.0, 1e-12);
}

TEST(CalibDiagnosis, SeedFloorSplitsTheScatterThatAveragesOutFromTheRest) {
  // r_s = mu + e_s: a common part mu (the lab specimens' own scatter, |mu|^2 = B) and a per-seed part
  // e_s of variance sigma^2 per element (A = n sigma^2): J(K)^2 = B + A / K
  const int n = 400, S = 64;
  std::mt19937 g(11);
  std::normal_distribution<double> nd(0, 1);
  std::vector<double> mu(n);
  for (auto& x : mu) x = 0.004 * nd(g);
  double B = 0;
  for (double x : mu) B += x * x;
  const double sigma = 0.006, A = n * sigma * sigma;
  std::vector<std::vector<double>> per_seed(S, mu);
  for (auto& v : per_seed)
    for (auto& x : v) x += sigma * nd(g);
  const SeedFloor f = seed_floor(per_seed);
  EXPECT_EQ(f.n_seeds, S);
  EXPECT_NEAR(f.A, A, 0.05 * A);
  EXPECT_NEAR(f.B, B, 0.1 * B);
  EXPECT_NEAR(f.J(4), std::sqrt(B + A / 4), 0.05 * std::sqrt(B + A / 4));
  EXPECT_GT(f.J(1), f.J(4));
  EXPECT_GT(f.J(4), std::sqrt(f.B));  // never below the part that does not average out
  // identical seeds: nothing averages out, and B is all of it
  const SeedFloor same = seed_floor(std::vector<std::vector<double>>(3, mu));
  EXPECT_NEAR(same.A, 0.0, 1e-15);
  EXPECT_NEAR(same.B, B, 1e-12);
  EXPECT_THROW(seed_floor({mu}), InputError);
  EXPECT_THROW(seed_floor({mu, std::vector<double>(n - 1)}), InputError);
}

TEST(CalibDiagnosis, LabDrawIsAboutOneWhenTheLabSpecimensScatterAsTheLoopSamples) {
  // the lab's curve is the mean of n_lab specimens, the loop's S samples scatter the same way: the
  // residual of loop sample s is x_s - mean(lab), so B estimates |mean(lab) - material mean|^2 ~ A/n_lab
  const int n = 60, S = 6, n_lab = 8, R = 400;
  std::mt19937 g(5);
  std::normal_distribution<double> nd(0, 1);
  const double sigma = 0.01;
  double sum = 0;
  int above = 0;
  for (int r = 0; r < R; ++r) {
    std::vector<double> lab(n, 0.0);
    for (int j = 0; j < n_lab; ++j)
      for (auto& x : lab) x += sigma * nd(g) / n_lab;
    std::vector<std::vector<double>> per_seed(S, std::vector<double>(n));
    for (auto& v : per_seed)
      for (int i = 0; i < n; ++i) v[i] = sigma * nd(g) - lab[i];
    const double d = seed_floor(per_seed).lab_draw(n_lab, 0.0);
    sum += d;
    above += d > kLabDrawFlag ? 1 : 0;
  }
  EXPECT_NEAR(sum / R, 1.0, 0.15);
  EXPECT_LT(above, R / 50);  // 60 independent points: an average draw is almost never flagged
  // an offset lab: every element 3 sigma/sqrt(n_lab) off -> B ~ 9 A / n_lab, lab_draw ~ 9
  std::vector<std::vector<double>> off(S, std::vector<double>(n));
  for (auto& v : off)
    for (auto& x : v) x = sigma * nd(g) + 3.0 * sigma / std::sqrt(double(n_lab));
  EXPECT_GT(seed_floor(off).lab_draw(n_lab, 0.0), kLabDrawFlag);
  SeedFloor f;
  f.A = 0.04;
  f.B = 0.005;
  EXPECT_NEAR(f.lab_draw(8, 0.0), 1.0, 1e-12);
  EXPECT_NEAR(f.lab_draw(8, 0.001), 0.8, 1e-12);  // the measurement noise is part of B, not of the draw
  EXPECT_EQ(f.lab_draw(8, 0.01), 0.0);            // a truth that misses the lab on its own specimens
  EXPECT_NEAR(f.J_average_draw(4, 8, 0.0), std::sqrt(0.005 + 0.01), 1e-12);
  EXPECT_NEAR(f.J_average_draw(4, 16, 0.001), std::sqrt(0.001 + 0.0025 + 0.01), 1e-12);
  f.A = 0;
  EXPECT_EQ(f.lab_draw(8, 0.0), 0.0);
}

TEST(CalibDiagnosis, BestRatioAndTheSeedsItNeeds) {
  EXPECT_NEAR(best_ratio(0.0, 0.1), 1.0, 1e-12);           // nothing to explain
  EXPECT_NEAR(best_ratio(0.3, 0.4), 0.8, 1e-12);           // base 0.5, perfect model 0.4
  EXPECT_NEAR(best_ratio(std::sqrt(3.0), 1.0), 0.5, 1e-12);  // halving needs U >= sqrt(3) F
  EXPECT_EQ(best_ratio(0.0, 0.0), 1.0);
  SeedFloor f;
  f.A = 0.04;  // J(1) = 0.2 without B
  f.B = 0.0;
  // U = 0.21: halving needs F^2 <= U^2 / 3 = 0.0147 -> K >= 0.04 / 0.0147 = 2.7
  EXPECT_EQ(seeds_needed(f, 0.21, 0.5), 3);
  EXPECT_EQ(seeds_needed(f, 1.0, 0.5), 1);
  f.B = 0.02;  // B > U^2 / 3: no number of seeds halves it
  EXPECT_EQ(seeds_needed(f, 0.21, 0.5), 0);
  EXPECT_EQ(seeds_needed(f, 0.0, 0.5), 0);
}

TEST(CalibOptimiser, BobyqaFindsTheMinimumOfABoundedQuadratic) {
  ParamSpace sp;
  sp.p = {FreeParam{"a", 1e6, 1e9, true}, FreeParam{"b", 0, 1, false}};
  auto f = [](const std::vector<double>& x) {
    const double u = std::log10(x[0]) - 7.5, v = x[1] - 0.3;
    return u * u + 4 * v * v;
  };
  const OptResult r = minimize_bobyqa(f, sp, {1e8, 0.8}, 60, 0.2, 1e-4);
  EXPECT_NEAR(std::log10(r.x[0]), 7.5, 0.02);
  EXPECT_NEAR(r.x[1], 0.3, 0.01);
  EXPECT_LE(r.evals, 60);
  EXPECT_EQ(r.trace_J.size(), static_cast<std::size_t>(r.evals));
}

TEST(CalibOptimiser, EveryEvaluationIsANewPointAndTheBudgetIsKept) {
  // NLopt asks for the start again after the loop evaluated it: that repeat must not spend the
  // budget (a 6-evaluation confirmation of 3 parameters would otherwise lose one of its probes)
  ParamSpace sp;
  for (const char* k : {"a", "b", "c"}) sp.p.push_back(FreeParam{k, 0, 1, false});
  int calls = 0;
  auto f = [&](const std::vector<double>& x) {
    ++calls;
    return (x[0] - 0.2) * (x[0] - 0.2) + (x[1] - 0.6) * (x[1] - 0.6) + (x[2] - 0.4) * (x[2] - 0.4);
  };
  const OptResult r = minimize_bobyqa(f, sp, {0.5, 0.5, 0.5}, 7, 0.1, 1e-3);
  EXPECT_EQ(calls, 7);
  EXPECT_EQ(r.evals, 7);
  for (std::size_t i = 0; i < r.trace_x.size(); ++i)
    for (std::size_t j = 0; j < i; ++j) EXPECT_NE(r.trace_x[i], r.trace_x[j]) << "points " << j << " and " << i;
}

TEST(CalibOptimiser, TheStartIsEvaluatedAtExactlyTheGivenPoint) {
  // A recalibration starts from a point already simulated; evaluating it at to_x(to_u(x0)) instead
  // (a different last bit for a log-scale modulus) re-runs a chaotic simulation and can end worse
  // than where it started (the KFS loop: 0.5501 came back as 0.5536).
  ParamSpace sp;
  sp.p = {FreeParam{"E", 1e7, 1e9, true}};
  double x0 = 0;
  for (double v = 5.854e7; v < 6e7; v += 1234.5)
    if (sp.to_x(sp.to_u({v}))[0] != v) {
      x0 = v;
      break;
    }
  ASSERT_GT(x0, 0) << "no start whose round trip through u changes it (the test would not test)";
  auto f = [&](const std::vector<double>& x) { return x[0] == x0 ? 0.0 : 1.0 + std::fabs(x[0] - x0) / x0; };
  const OptResult r = minimize_bobyqa(f, sp, {x0}, 4, 0.2, 1e-4);
  ASSERT_FALSE(r.trace_x.empty());
  EXPECT_EQ(r.trace_x[0][0], x0);
  EXPECT_EQ(r.J, 0.0) << "the start's own value was not kept as the best";
  EXPECT_EQ(r.x[0], x0);
}

TEST(CalibOptimiser, AStartNearABoundIsSearchedAroundItselfNotMovedOntoBoundPlusTheStep) {
  // The eighth run's confirming refit: stiffening s = 0.19 in [0, 10] (u 0.019) with a trust radius
  // of 0.1 (1.0 in s). NLopt's BOBYQA moved the start to s = 1 and built its model there; the
  // refit never probed near 0.19. With the step shortened to the distance to the bound, the first
  // model's points stay within that distance of the start in that coordinate.
  ParamSpace sp;
  sp.p = {FreeParam{"s", 0, 10, false}, FreeParam{"m", 0, 1, false}};
  auto f = [](const std::vector<double>& x) { return (x[0] - 0.3) * (x[0] - 0.3) + (x[1] - 0.45) * (x[1] - 0.45); };
  const std::vector<double> x0{0.19, 0.5};
  const OptResult r = minimize_bobyqa(f, sp, x0, 40, 0.1, 1e-3);
  const std::size_t n = sp.size();
  ASSERT_GE(r.trace_x.size(), 2 * n + 1);
  for (std::size_t i = 1; i <= 2 * n; ++i) {  // the first model's points (the start itself is trace 0)
    EXPECT_LE(std::fabs(r.trace_x[i][0] - x0[0]), 0.19 + 1e-9) << "point " << i << " s = " << r.trace_x[i][0];
    EXPECT_LE(std::fabs(r.trace_x[i][1] - x0[1]), 0.1 + 1e-9) << "point " << i << " m = " << r.trace_x[i][1];
  }
  // NLopt's rescaling round trip must not bring the start back an ulp away (a new DEM run with its
  // own chaotic scatter, and one evaluation of the budget spent on it)
  for (std::size_t i = 1; i < r.trace_x.size(); ++i)
    EXPECT_FALSE(std::fabs(r.trace_x[i][0] - x0[0]) < 1e-9 && std::fabs(r.trace_x[i][1] - x0[1]) < 1e-9)
        << "point " << i << " is the start again: " << r.trace_x[i][0] - x0[0] << ", " << r.trace_x[i][1] - x0[1];
  EXPECT_NEAR(r.x[0], 0.3, 0.02);
  EXPECT_NEAR(r.x[1], 0.45, 0.01);
  // the steps themselves: shortened near a bound, floored, full length on a bound and far from one
  const std::vector<double> dx = initial_steps({0.019, 0.5, 0.0, 0.001, 0.97}, 0.1);
  EXPECT_DOUBLE_EQ(dx[0], 0.019);
  EXPECT_DOUBLE_EQ(dx[1], 0.1);
  EXPECT_DOUBLE_EQ(dx[2], 0.1);
  EXPECT_DOUBLE_EQ(dx[3], kMinInitialStepShare * 0.1);
  EXPECT_NEAR(dx[4], 0.03, 1e-12);
}

TEST(CalibOptimiser, ARestartSpendsTheRestOfTheBudgetFromTheBestPoint) {
  // A quadratic bowl under a ripple (the DEM objective's chaotic scatter makes such false minima):
  // one BOBYQA run converges in a dip long before its budget; with restart it starts again from its best point,
  // never re-evaluates a point, keeps the budget, and ends no worse (here: better).
  ParamSpace sp;
  sp.p = {FreeParam{"a", 0, 1, false}, FreeParam{"b", 0, 1, false}};
  auto f = [](const std::vector<double>& x) {
    const double q = (x[0] - 0.31) * (x[0] - 0.31) + 2 * (x[1] - 0.64) * (x[1] - 0.64);
    return q + 0.02 * std::sin(40 * x[0]) * std::cos(36 * x[1]);  // dips ~0.1 apart, the trust radius's scale
  };
  const int budget = 40;
  const OptResult one = minimize_bobyqa(f, sp, {0.8, 0.2}, budget, 0.15, 0.02, false);
  ASSERT_LT(one.evals, budget - 5) << "one run used its budget: nothing to restart (the test would not test)";
  EXPECT_EQ(one.restarts, 0);
  const OptResult re = minimize_bobyqa(f, sp, {0.8, 0.2}, budget, 0.15, 0.02, true);
  EXPECT_GE(re.restarts, 1);
  EXPECT_GT(re.evals, one.evals);
  EXPECT_LE(re.evals, budget);
  EXPECT_LE(re.J, one.J);
  EXPECT_LT(re.J, one.J) << "the restarts found nothing better";
  // the first run is the same run: the restart only continues it
  for (int i = 0; i < one.evals; ++i) EXPECT_EQ(re.trace_x[i], one.trace_x[i]) << "evaluation " << i;
  for (std::size_t i = 0; i < re.trace_x.size(); ++i)
    for (std::size_t j = 0; j < i; ++j) EXPECT_NE(re.trace_x[i], re.trace_x[j]) << "points " << j << " and " << i;
  EXPECT_NE(re.status.find("restart"), std::string::npos) << re.status;
}

TEST(CalibOptimiser, TheGaussNewtonStepIsTheBoundedLeastSquaresMinimum) {
  // r(u + d) = r + C d for a linear residual: inside the box the step is the exact solution; with a
  // short trust box it is the box-constrained minimum (checked against a fine grid), and a
  // coordinate the residual does not see is not moved.
  const std::vector<std::vector<double>> C = {{1.0, 0.5, -0.2}, {0.9, 0.6, 0.1}, {0.0, 0.0, 0.0}};
  const std::vector<double> u{0.3, 0.4, 0.5}, target{0.42, 0.31, 0.9};
  std::vector<double> r(3, 0.0);  // r = C (u - target): zero at the target
  for (std::size_t j = 0; j < 3; ++j)
    for (std::size_t k = 0; k < 3; ++k) r[k] += C[j][k] * (u[j] - target[j]);
  const std::vector<double> d = gauss_newton_step(r, C, u, 0.5);
  EXPECT_NEAR(u[0] + d[0], target[0], 1e-6);
  EXPECT_NEAR(u[1] + d[1], target[1], 1e-6);
  EXPECT_NEAR(d[2], 0.0, 1e-9) << "a direction the residual does not see";
  auto q = [&](double a, double b) {
    double s = 0;
    for (std::size_t k = 0; k < 3; ++k) s += std::pow(r[k] + C[0][k] * a + C[1][k] * b, 2);
    return s;
  };
  const double box = 0.05;
  const std::vector<double> db = gauss_newton_step(r, C, u, box);
  EXPECT_LE(std::fabs(db[0]), box + 1e-12);
  EXPECT_LE(std::fabs(db[1]), box + 1e-12);
  double qmin = 1e300;
  for (int i = 0; i <= 400; ++i)
    for (int j = 0; j <= 400; ++j) qmin = std::min(qmin, q(-box + 2 * box * i / 400.0, -box + 2 * box * j / 400.0));
  EXPECT_LE(q(db[0], db[1]), qmin + 1e-9);
  // the parameter bounds are part of the box: from u = 0.98 no step beyond 1
  const std::vector<double> de = gauss_newton_step({-1.0}, {{1.0}}, {0.98}, 0.5);
  EXPECT_NEAR(de[0], 0.02, 1e-12);
}

TEST(CalibOptimiser, GaussNewtonFollowsAValleyBetweenParameters) {
  // A valley: an effect parameter s that two base parameters can partly stand in for
  // (per unit of s the best e falls by 0.05 and the best m rises by 0.03; what is left of s's own
  // signal is weak), with the start near s's lower bound. The
  // Gauss-Newton refit moves along the valley to its end within a budget of 16; it
  // evaluates its start first exactly, batches n differences then the 3-point line, keeps the
  // budget and the bounds, and ends below BOBYQA with the same budget and radius (reported).
  ParamSpace sp;
  sp.p = {FreeParam{"e", 0, 1, false}, FreeParam{"m", 0, 1, false}, FreeParam{"s", 0, 10, false}};
  const double s_true = 1.0;
  auto res = [&](const std::vector<double>& x) {
    const double e = x[0] - (0.45 - 0.05 * (x[2] - s_true)), m = x[1] - (0.45 + 0.03 * (x[2] - s_true));
    return std::vector<double>{4 * e + 0.5 * m, 3 * m - e, 0.05 * (x[2] - s_true) + 0.3 * e * m,
                               0.02 * (x[2] - s_true) * (x[2] - s_true) / 10.0};
  };
  std::vector<std::size_t> batch;
  ResidualBatch f = [&](const std::vector<std::vector<double>>& xs) {
    batch.push_back(xs.size());
    std::vector<std::vector<double>> out;
    for (const auto& x : xs) {
      for (std::size_t i = 0; i < x.size(); ++i) {
        EXPECT_GE(x[i], sp.p[i].lo);
        EXPECT_LE(x[i], sp.p[i].hi);
      }
      out.push_back(res(x));
    }
    return out;
  };
  const std::vector<double> x0{0.52, 0.39, 0.2};
  const int budget = 16;
  const OptResult g = minimize_gauss_newton(f, sp, x0, budget, 0.2, 0.05, 0.01);
  ASSERT_FALSE(g.trace_x.empty());
  EXPECT_EQ(g.trace_x[0], x0);
  EXPECT_LE(g.evals, budget);
  EXPECT_EQ(g.evals, static_cast<int>(g.trace_x.size()));
  ASSERT_GE(batch.size(), 3u);
  EXPECT_EQ(batch[0], 1u);
  for (std::size_t i = 1; i < batch.size(); ++i) EXPECT_EQ(batch[i], i % 2 == 1 ? sp.size() : 3u) << "batch " << i;
  auto J = [&](const std::vector<double>& x) {
    double s = 0;
    for (double v : res(x)) s += v * v;
    return std::sqrt(s);
  };
  const double J0 = J(x0);
  EXPECT_NEAR(g.J, J(g.x), 1e-12);
  EXPECT_LT(g.J, 0.1 * J0) << "from J " << J0 << " to " << g.J << " at s = " << g.x[2];
  EXPECT_NEAR(g.x[2], s_true, 0.3);
  const OptResult b = minimize_bobyqa(J, sp, x0, budget, 0.1, 0.02, true);
  EXPECT_LT(g.J, b.J) << "BOBYQA with the same budget: J " << b.J << " at s = " << b.x[2];
  // never worse than the start, whatever the residual
  const OptResult flat = minimize_gauss_newton(
      [](const std::vector<std::vector<double>>& xs) {
        std::vector<std::vector<double>> out;
        for (const auto& x : xs) out.push_back({1.0 + 0.1 * std::sin(50 * x[0] + 31 * x[1] + 7 * x[2])});
        return out;
      },
      sp, x0, budget, 0.2, 0.05, 0.01);
  EXPECT_LE(flat.J, 1.0 + 0.1 * std::sin(50 * x0[0] + 31 * x0[1] + 7 * x0[2]) + 1e-15);
  EXPECT_LE(flat.evals, budget);
}

// ---------------------------------------------------------------- config

TEST(CalibConfigFile, UnknownKeysAndBadValuesAreNamed) {
  EXPECT_NO_THROW(CalibConfig::from_string("[objective]\nw_q = 2.0\n[solver.sample]\nscale = 0.3\n"));
  const CalibConfig c = CalibConfig::from_string("[objective]\nw_v = 0.5\n[solver.sample]\nscale = 0.3\n");
  EXPECT_DOUBLE_EQ(c.w_v, 0.5);
  EXPECT_DOUBLE_EQ(c.base_solver_config().get_real("sample.scale"), 0.3);
  auto msg = [](const std::string& t) {
    try {
      CalibConfig::from_string(t, "c.toml");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(msg("[objective]\nwq = 1\n").find("unknown calibration key 'objective.wq'"), std::string::npos);
  EXPECT_NE(msg("[objective]\nw_q = -1\n").find("objective.w_q"), std::string::npos);
  EXPECT_NE(msg("[solver.sample]\nscal = 1\n").find("scal"), std::string::npos);
  EXPECT_NE(msg("[diagnosis]\ncriterion = \"xyz\"\n").find("aic or bic"), std::string::npos);
  EXPECT_EQ(CalibConfig().recalibrate_method, "gauss-newton");
  EXPECT_EQ(CalibConfig::from_string("[diagnosis]\nrecalibrate_method = \"bobyqa\"\n").recalibrate_method, "bobyqa");
  EXPECT_NE(msg("[diagnosis]\nrecalibrate_method = \"lm\"\n").find("gauss-newton or bobyqa"), std::string::npos);
  // synthetic tests: [sigma3, Dr] or [sigma3, Dr, rate, H/D] (0 = not given)
  const CalibConfig s = CalibConfig::from_string("[synthesize]\ntests = [[50.0, 70.0], [100.0, 60.0, 0.5, 1.0]]\n");
  ASSERT_EQ(s.syn_tests.size(), 2u);
  EXPECT_EQ(s.syn_tests[0], (std::vector<double>{50, 70, 0, 0}));
  EXPECT_EQ(s.syn_tests[1], (std::vector<double>{100, 60, 0.5, 1.0}));
  EXPECT_NE(msg("[synthesize]\ntests = [[50.0, 70.0, 0.5]]\n").find("strain_rate_pct_per_min, H_over_D"), std::string::npos);
  EXPECT_NE(msg("[synthesize]\ntests = [[50.0, 70.0, 0.5, 20.0]]\n").find("H/D"), std::string::npos);
  EXPECT_NE(msg("[mapping]\nrate_ref_pct_per_min = -1\n").find("mapping.rate_ref_pct_per_min"), std::string::npos);
  // synthetic isotropic tests: [Dr, p1, p2, ...], increasing levels
  const CalibConfig iso = CalibConfig::from_string("[synthesize]\niso_tests = [[70.0, 25.0, 100.0, 800.0]]\n");
  ASSERT_EQ(iso.syn_iso_tests.size(), 1u);
  EXPECT_EQ(iso.syn_iso_tests[0], (std::vector<double>{70, 25, 100, 800}));
  EXPECT_NE(msg("[synthesize]\niso_tests = [[70.0, 25.0, 50.0]]\n").find("three levels or more"), std::string::npos);
  EXPECT_NE(msg("[synthesize]\niso_tests = [[70.0, 25.0, 100.0, 50.0]]\n").find("must increase"), std::string::npos);
  // specimens per synthetic test: 1 by default, at least 1
  EXPECT_EQ(CalibConfig().syn_specimens, 1);
  EXPECT_EQ(CalibConfig::from_string("[synthesize]\nspecimens = 4\n").syn_specimens, 4);
  EXPECT_NE(msg("[synthesize]\nspecimens = 0\n").find("synthesize.specimens"), std::string::npos);
}
