// stepover check: metrics over selected runs, `where` selectors, and the exit codes
// of the binary (0 all ok, 1 a broken bound named, 2 malformed bounds or summary).
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>

#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/error.h"
#include "eval/check.h"
#include "eval/metrics.h"
#include "tests/run_stepover.h"

namespace stepover::eval {
namespace {
namespace check_test {
namespace fs = std::filesystem;
using json = nlohmann::json;

std::string TmpDir(const std::string& name) {
  const char* t = std::getenv("STEPOVER_TEST_TMP");
  fs::path p = fs::path(t ? t : "/tmp") / ("check_test_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

// Ten runs of "robust" with height errors 1..10 mm at read_sigma 0..9, one missed.
RunTable MakeTable() {
  RunTable t;
  for (int i = 0; i < 10; ++i) {
    RunRecord r;
    r.scene = "s" + std::to_string(i);
    r.method = "robust";
    r.factors = {{"noise", i < 5 ? "low" : "high"}};
    r.keys = {{"sensor.noise.read_sigma", double(i)}};
    r.true_dim[0] = 0.1, r.true_dim[1] = 0.05, r.true_dim[2] = 0.1;
    r.gt_crossable = true;
    r.clearance = 0.02;
    r.detected = i != 9;
    r.meas_dim[0] = 0.1, r.meas_dim[1] = 0.05, r.meas_dim[2] = 0.1 + 0.001 * (i + 1);
    r.crossable = true;
    r.step_height = r.meas_dim[2] + 0.02;
    t.AddRun(r);
  }
  // One underestimate: unsafe (step height below true height + clearance).
  t.runs[0].meas_dim[2] = 0.099;
  t.runs[0].step_height = 0.119;
  t.base_keys = {{"camera.width", 640}};
  return t;
}

Bound B(const std::string& metric, const std::string& axis, double max, json where = json::object()) {
  Bound b;
  b.method = "robust";
  b.metric = metric;
  b.axis = axis;
  b.has_max = true;
  b.max = max;
  b.where = where;
  return b;
}

TEST(Check, MetricsAndSelectors) {
  const RunTable t = MakeTable();
  // Detected height errors: 1 (run 0), 2..9 mm -> mean 5, max 9; p95 over 9 values.
  auto r = CheckBounds(t, {B("abs_error_mm.mean", "height", 5.01), B("abs_error_mm.max", "height", 8.9),
                           B("abs_error_mm.p95", "height", 100), B("abs_error_mm.mean", "length", 0.0)});
  EXPECT_NEAR(r[0].value, 5.0, 1e-9);
  EXPECT_TRUE(r[0].ok);
  EXPECT_EQ(r[0].n, 10);
  EXPECT_NEAR(r[1].value, 9.0, 1e-9);
  EXPECT_FALSE(r[1].ok);
  EXPECT_NEAR(r[2].value, 8.6, 1e-9);  // 95th percentile of 1..9: 1 + 0.95 * 8
  EXPECT_TRUE(r[3].ok);
  // Selectors: a numeric range on a scene key, a string on a factor, a base key.
  r = CheckBounds(t, {B("abs_error_mm.max", "height", 3.01, {{"sensor.noise.read_sigma", {0, 2}}}),
                      B("abs_error_mm.max", "height", 3.0, {{"noise", "high"}}),
                      B("abs_error_mm.max", "height", 9.0, {{"camera.width", {600, 700}}}),
                      B("abs_error_mm.max", "height", 9.0, {{"noise", "none"}})});
  EXPECT_EQ(r[0].n, 3);
  EXPECT_NEAR(r[0].value, 3.0, 1e-9);
  EXPECT_TRUE(r[0].ok);
  EXPECT_EQ(r[1].n, 5);
  EXPECT_FALSE(r[1].ok);
  EXPECT_EQ(r[2].n, 10);
  EXPECT_EQ(r[3].n, 0);
  EXPECT_FALSE(r[3].ok);  // no run: broken, never vacuously ok
  // Rates.
  Bound det = B("detection_rate", "", 0);
  det.has_max = false, det.has_min = true, det.min = 0.95;
  r = CheckBounds(t, {det, B("unsafe_rate", "", 0.05), B("rel_error_pct.max", "all", 9.01)});
  EXPECT_NEAR(r[0].value, 0.9, 1e-12);
  EXPECT_FALSE(r[0].ok);
  EXPECT_NE(r[0].Line().find("BROKEN"), std::string::npos);
  EXPECT_NEAR(r[1].value, 0.1, 1e-12);
  EXPECT_FALSE(r[1].ok);
  EXPECT_NEAR(r[2].value, 9.0, 1e-9);
  EXPECT_TRUE(r[2].ok);
}

// Sigma coverage as a bound: 400 runs whose errors are N(0, sigma) with the sigma each
// reports: within 1 sigma ~68 %, 2 sigma ~95 %, and the goal's bounds (60-80 %, >= 93 %)
// hold. The same errors with the reported sigma halved (an over-confident method) break
// both; doubled (under-confident) break the 1-sigma upper bound.
TEST(Check, SigmaCoverageBoundsCatchAMiscalibratedSigma) {
  auto table = [](double sigma_factor) {
    RunTable t;
    std::mt19937 rng(11);
    std::normal_distribution<double> n01(0.0, 1.0);
    for (int i = 0; i < 400; ++i) {
      RunRecord r;
      r.scene = "s" + std::to_string(i);
      r.method = "robust";
      r.detected = true;
      for (int a = 0; a < 3; ++a) {
        const double sigma = 0.001 * (1 + i % 4);  // 1..4 mm
        r.true_dim[a] = 0.1;
        r.meas_dim[a] = 0.1 + sigma * n01(rng);
        r.sigma_dim[a] = sigma * sigma_factor;
      }
      t.AddRun(r);
    }
    return t;
  };
  auto bounds = [] {
    std::vector<Bound> b;
    for (const char* axis : {"length", "width", "height"}) {
      Bound lo = B("sigma_coverage.1", axis, 0.80);
      lo.has_min = true, lo.min = 0.60;
      Bound two = B("sigma_coverage.2", axis, 1.0);
      two.has_min = true, two.min = 0.93;
      b.push_back(lo);
      b.push_back(two);
    }
    return b;
  };
  const auto good = CheckBounds(table(1.0), bounds());
  for (const BoundResult& r : good) {
    EXPECT_TRUE(r.ok) << r.Line();
    EXPECT_EQ(r.n, 400);
  }
  EXPECT_NEAR(good[0].value, 0.683, 0.06);
  EXPECT_NEAR(good[1].value, 0.954, 0.03);
  for (const BoundResult& r : CheckBounds(table(0.5), bounds())) EXPECT_FALSE(r.ok) << r.Line();
  const auto wide = CheckBounds(table(2.0), bounds());
  for (size_t i = 0; i < wide.size(); i += 2) EXPECT_FALSE(wide[i].ok) << wide[i].Line();
  // summary.json's sigma_coverage carries the same fractions.
  const json j = ToJson(ComputeStats([&] {
    static const RunTable t = table(1.0);
    std::vector<const RunRecord*> v;
    for (const auto& r : t.runs) v.push_back(&r);
    return v;
  }()));
  EXPECT_NEAR(j["sigma_coverage"]["length"]["within_1_sigma"].get<double>(), good[0].value, 1e-12);
  EXPECT_EQ(j["sigma_coverage"]["all"]["n"].get<int>(), 1200);
  // With each fraction its 95 % Wilson interval, which holds the fraction; none for "all".
  const json iv = j["sigma_coverage"]["length"]["interval_95"]["within_1_sigma"];
  EXPECT_NEAR(iv[0].get<double>(), good[0].interval.lo, 1e-12);
  EXPECT_LT(iv[0].get<double>(), good[0].value);
  EXPECT_GT(iv[1].get<double>(), good[0].value);
  EXPECT_FALSE(j["sigma_coverage"]["all"].contains("interval_95"));
  EXPECT_NE(good[0].Line().find("; 95 % interval "), std::string::npos) << good[0].Line();
  // A coverage bound over "all" (three axes of the same runs, not independent) gets none.
  const auto pooled = CheckBounds(table(1.0), {B("sigma_coverage.1", "all", 1.0)});
  EXPECT_TRUE(std::isnan(pooled[0].interval.lo));
  EXPECT_EQ(pooled[0].Line().find("interval"), std::string::npos) << pooled[0].Line();
}

// The Wilson score interval against figures computed independently (the textbook
// formula in Python): 19 of 24, 205 of 243, none and all of 24.
TEST(Check, WilsonIntervalOfAProportion) {
  const Interval a = WilsonInterval(19.0 / 24, 24);
  EXPECT_NEAR(a.lo, 0.595295, 1e-6);
  EXPECT_NEAR(a.hi, 0.907552, 1e-6);
  const Interval b = WilsonInterval(205.0 / 243, 243);
  EXPECT_NEAR(b.lo, 0.792649, 1e-6);
  EXPECT_NEAR(b.hi, 0.883899, 1e-6);
  const Interval none = WilsonInterval(0.0, 24), all = WilsonInterval(1.0, 24);
  EXPECT_EQ(none.lo, 0.0);
  EXPECT_NEAR(none.hi, 0.137976, 1e-6);
  EXPECT_NEAR(all.lo, 0.862024, 1e-6);
  EXPECT_LE(all.hi, 1.0);
  EXPECT_TRUE(std::isnan(WilsonInterval(0.5, 0).lo));
  // A rate bound carries one; an error bound none.
  RunTable t;
  for (int i = 0; i < 24; ++i) {
    RunRecord r;
    r.scene = "s" + std::to_string(i);
    r.method = "robust";
    r.detected = i < 19;
    for (int a = 0; a < 3; ++a) r.true_dim[a] = 0.1, r.meas_dim[a] = 0.1;
    t.AddRun(r);
  }
  Bound det = B("detection_rate", "", 1.0);
  const auto r = CheckBounds(t, {det, B("abs_error_mm.max", "all", 1.0)});
  EXPECT_NEAR(r[0].interval.lo, 0.595295, 1e-6);
  EXPECT_TRUE(std::isnan(r[1].interval.lo));
  EXPECT_EQ(r[1].Line().find("interval"), std::string::npos);
}

TEST(Check, RunsJsonRoundTrip) {
  const RunTable t = MakeTable();
  const RunTable back = RunsFromJson(RunsJson(t), "runs.json");
  ASSERT_EQ(back.runs.size(), t.runs.size());
  EXPECT_EQ(back.factor_names, t.factor_names);
  EXPECT_DOUBLE_EQ(back.runs[3].meas_dim[2], t.runs[3].meas_dim[2]);
  EXPECT_EQ(back.runs[9].detected, false);
  EXPECT_EQ(back.runs[4].Lookup("sensor.noise.read_sigma"), 4.0);
}

TEST(Check, BadBoundsAreInputErrors) {
  auto bad = [](const std::string& text, const std::string& key) {
    try {
      ParseBounds(json::parse(text), "b.json");
      ADD_FAILURE() << text;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  bad(R"({"bound": []})", "bound");
  bad(R"({"bounds": [{"metric": "abs_error_mm.p95", "max": 1}]})", "bounds[0].axis");
  bad(R"({"bounds": [{"metric": "abs_error.p95", "axis": "height", "max": 1}]})", "bounds[0].metric");
  bad(R"({"bounds": [{"metric": "detection_rate"}]})", "bounds[0]");
  bad(R"({"bounds": [{"metric": "unsafe_rate", "max": 0, "where": {"x": [3, 1]}}]})", "bounds[0].where.x");
  bad(R"({"bounds": [{"metric": "unsafe_rate", "maximum": 0}]})", "bounds[0].maximum");
  bad(R"({"bounds": [{"metric": "unsafe_rate", "max": 0, "gap": ""}]})", "bounds[0].gap");
}

// The exit code; stdout in *out.
int RunStepover(const std::string& args, std::string* out) {
  int rc = -1;
  *out = test_util::RunStepover(args, &rc);
  return rc;
}

TEST(CheckBinary, ExitCodes) {
  const std::string dir = TmpDir("binary");
  WriteFileAtomic(dir + "/runs.json", RunsJson(MakeTable()).dump());
  WriteFileAtomic(dir + "/summary.json", json({{"sweep", "synthetic"}, {"overall", json::object()}}).dump());
  WriteFileAtomic(dir + "/ok.json", R"({"bounds": [
    {"method": "robust", "metric": "abs_error_mm.max", "axis": "height", "max": 3.01, "where": {"sensor.noise.read_sigma": [0, 2]}},
    {"method": "robust", "metric": "detection_rate", "min": 0.85}]})");
  WriteFileAtomic(dir + "/broken.json", R"({"bounds": [
    {"method": "robust", "metric": "abs_error_mm.max", "axis": "height", "max": 3.01, "where": {"sensor.noise.read_sigma": [0, 2]}},
    {"method": "robust", "metric": "abs_error_mm.p95", "axis": "height", "max": 2.0}]})");
  WriteFileAtomic(dir + "/malformed.json", R"({"bounds": [{"method": "robust", "metric": "abs_error_mm.p95", "max": 2.0}]})");
  WriteFileAtomic(dir + "/notjson.json", R"({"bounds": [)");
  std::string out;
  EXPECT_EQ(RunStepover("check " + dir + "/summary.json --bounds " + dir + "/ok.json", &out), 0) << out;
  EXPECT_NE(out.find("ok     robust abs_error_mm.max[height]"), std::string::npos) << out;
  EXPECT_EQ(RunStepover("check " + dir + "/summary.json --bounds " + dir + "/broken.json", &out), 1) << out;
  EXPECT_NE(out.find("BROKEN robust abs_error_mm.p95[height]: 8.6"), std::string::npos) << out;
  EXPECT_NE(out.find("1 of 2 bounds broken"), std::string::npos) << out;
  // A known gap (a goal not met yet, "gap"): reported, not failing unless --strict; the
  // limit stays the goal's. A gap that holds again is reported closed.
  WriteFileAtomic(dir + "/gap.json", R"({"bounds": [
    {"method": "robust", "metric": "detection_rate", "min": 0.85, "gap": "0.8 measured"},
    {"method": "robust", "metric": "abs_error_mm.p95", "axis": "height", "max": 2.0, "gap": "8.6 mm measured"}]})");
  EXPECT_EQ(RunStepover("check " + dir + "/summary.json --bounds " + dir + "/gap.json", &out), 0) << out;
  EXPECT_NE(out.find("GAP    robust abs_error_mm.p95[height]: 8.6 (limit <= 2;"), std::string::npos) << out;
  EXPECT_NE(out.find("[known gap: 8.6 mm measured]"), std::string::npos) << out;
  EXPECT_NE(out.find("[gap closed, it was: 0.8 measured]"), std::string::npos) << out;
  EXPECT_NE(out.find("0 of 2 bounds broken; 1 known gap"), std::string::npos) << out;
  EXPECT_EQ(RunStepover("check " + dir + "/summary.json --bounds " + dir + "/gap.json --strict", &out), 1) << out;
  EXPECT_NE(out.find("1 of 2 bounds broken"), std::string::npos) << out;
  EXPECT_EQ(RunStepover("check " + dir + "/summary.json --bounds " + dir + "/malformed.json", &out), 2);
  EXPECT_EQ(RunStepover("check " + dir + "/summary.json --bounds " + dir + "/notjson.json", &out), 2);
  EXPECT_EQ(RunStepover("check " + dir + "/ok.json --bounds " + dir + "/ok.json", &out), 2);  // not a summary
  EXPECT_EQ(RunStepover("check " + dir + "/missing.json --bounds " + dir + "/ok.json", &out), 2);
}

}  // namespace check_test
}  // namespace
}  // namespace stepover::eval
