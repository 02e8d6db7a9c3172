// Per-run metrics on a constructed pair: segmentation IoU, dense-disparity EPE and
// bad-t in the true box, the analytic budget, the decision and unsafe verdicts, and
// the aggregate statistics.
#include <cmath>

#include <gtest/gtest.h>

#include "core/calib.h"
#include "eval/evaluate.h"
#include "eval/metrics.h"
#include "eval/report.h"

namespace stepover::eval {
namespace {
namespace metrics_test {
using json = nlohmann::json;

render::StereoPair MakePair() {
  render::StereoPair p;
  p.calib = MakeParallelRig(200, 100, 600, 600, 99.5, 49.5, 0.06);
  p.mask_left = cv::Mat(100, 200, CV_16UC1, cv::Scalar(0));
  p.mask_left(cv::Rect(50, 20, 40, 50)).setTo(1);    // 2000 px, box 1 (far)
  p.mask_left(cv::Rect(120, 20, 20, 20)).setTo(2);   // box 2 (near): the true obstacle
  p.disp0 = cv::Mat(100, 200, CV_32FC1, cv::Scalar(72.0f));
  p.depth_left = cv::Mat(100, 200, CV_32FC1, cv::Scalar(0.5f));
  json far = {{"length", 0.3}, {"width", 0.2}, {"height", 0.1}, {"corners_left", {{0, 0, 0.9}, {0, 0, 1.0}}}};
  json near = {{"length", 0.1}, {"width", 0.05}, {"height", 0.12}, {"corners_left", {{0, 0, 0.45}, {0, 0, 0.6}}}};
  p.truth = {{"scene", {{"name", "t"}, {"robot", {{"clearance", 0.02}}}}},
             {"boxes", {far, near}},
             {"decision", {{"crossable", true}, {"step_height", 0.14}, {"step_length", 0.27}}}};
  return p;
}

TEST(Metrics, RunFromConstructedPair) {
  const render::StereoPair pair = MakePair();
  pipeline::Measurement m;
  m.method = "paper";
  m.mask = cv::Mat(100, 200, CV_8UC1, cv::Scalar(0));
  m.mask(cv::Rect(125, 20, 20, 20)).setTo(255);  // shifted 5 px: IoU = 300 / 500
  m.disparity = cv::Mat(100, 200, CV_32FC1, cv::Scalar(std::numeric_limits<float>::infinity()));
  m.disparity(cv::Rect(120, 20, 20, 10)).setTo(72.3f);  // error 0.3
  m.disparity(cv::Rect(120, 30, 20, 10)).setTo(73.5f);  // error 1.5
  pipeline::Obstacle o;
  o.length = 0.102, o.width = 0.049, o.height = 0.118;
  o.decision = {true, 0.138, 0.27};
  m.obstacles.push_back(o);
  m.stages.push_back({"segmentation", 2.0, {{"mask_area", 400}}});
  m.stages.push_back({"sparse_matching", 5.0, {{"keypoints", 128}, {"matches", 31}, {"inliers", 30}}});
  m.stages.push_back({"floor_fit", 1.0, {{"inliers", 999}}});
  m.total_ms = 8.0;
  const RunRecord r = MakeRun(pair, m, MetricsOptions{});
  EXPECT_DOUBLE_EQ(r.true_dim[0], 0.1);  // the nearer box
  EXPECT_DOUBLE_EQ(r.true_dim[2], 0.12);
  EXPECT_NEAR(r.seg_iou, 300.0 / 500.0, 1e-12);
  EXPECT_EQ(r.keypoints, 128);
  EXPECT_EQ(r.matches, 31);
  EXPECT_EQ(r.inliers, 30);  // from the matching stage, not the floor fit
  EXPECT_NEAR(r.disp_epe, 0.9, 1e-5);
  EXPECT_NEAR(r.disp_bad05, 50.0, 1e-9);
  EXPECT_NEAR(r.disp_bad1, 50.0, 1e-9);
  EXPECT_NEAR(r.disp_bad2, 0.0, 1e-9);
  EXPECT_NEAR(r.disp_coverage, 1.0, 1e-12);
  EXPECT_NEAR(r.obstacle_z, 0.5, 1e-7);
  EXPECT_NEAR(r.sigma_z_budget, 0.25 * 0.1 / 36.0, 1e-9);  // Z^2 sigma_d / (f B)
  EXPECT_NEAR(r.sigma_z_epe, 0.25 * 0.9 / 36.0, 1e-7);
  EXPECT_NEAR(r.ErrorMm(0), 2.0, 1e-9);
  EXPECT_NEAR(r.ErrorPct(2), -100.0 * 0.002 / 0.12, 1e-9);
  EXPECT_TRUE(r.DecisionCorrect());
  // Height under-estimated by 2 mm: the 0.138 m lift is below 0.12 + 0.02.
  EXPECT_TRUE(r.Unsafe());
  RunRecord safe = r;
  safe.step_height = 0.141;
  EXPECT_FALSE(safe.Unsafe());
  RunRecord wrong = safe;
  wrong.gt_crossable = false;
  EXPECT_TRUE(wrong.Unsafe());
  EXPECT_FALSE(wrong.DecisionCorrect());
  RunRecord miss = r;
  miss.detected = false;
  EXPECT_FALSE(miss.Unsafe());
  EXPECT_FALSE(miss.DecisionCorrect());

  // Aggregates: a miss lowers the detection rate and the decision accuracy, not the errors.
  const GroupStats s = ComputeStats({&r, &safe, &miss, &wrong});
  EXPECT_EQ(s.n, 4);
  EXPECT_EQ(s.detected, 3);
  EXPECT_DOUBLE_EQ(s.detection_rate, 0.75);
  EXPECT_DOUBLE_EQ(s.decision_accuracy, 0.5);
  EXPECT_DOUBLE_EQ(s.unsafe_rate, 0.5);
  EXPECT_EQ(s.axis[3].n, 9);
  EXPECT_NEAR(s.axis[0].abs_mean, 2.0, 1e-9);
  EXPECT_NEAR(s.axis[2].signed_mean, -2.0, 1e-9);
  double v = 0;
  EXPECT_TRUE(MetricValue(s, "abs_error_mm.max", "all", v));
  EXPECT_NEAR(v, 2.0, 1e-9);
  EXPECT_FALSE(MetricValue(s, "abs_error_mm.max", "depth", v));
}

// Dense disparity on the visible floor: the floor's pixels the right camera sees, with
// the box's pixels and the occluded ones left out; the aggregate means over every run.
TEST(Metrics, FloorDisparityOverTheVisibleFloor) {
  render::StereoPair pair = MakePair();
  pair.occlusion_left = cv::Mat(100, 200, CV_8UC1, cv::Scalar(0));
  pair.occlusion_left(cv::Rect(0, 0, 10, 100)).setTo(255);  // 1000 px hidden from the right
  pair.disp0(cv::Rect(190, 0, 10, 10)).setTo(std::numeric_limits<float>::infinity());  // 100 px no truth
  pipeline::Measurement m;
  m.method = "robust";
  m.disparity = cv::Mat(100, 200, CV_32FC1, cv::Scalar(std::numeric_limits<float>::infinity()));
  m.disparity(cv::Rect(10, 80, 100, 10)).setTo(72.5f);   // 1000 floor px, error 0.5
  m.disparity(cv::Rect(150, 80, 40, 10)).setTo(74.0f);   // 400 floor px, error 2 (bad-1)
  m.disparity(cv::Rect(0, 80, 10, 10)).setTo(80.0f);     // occluded: not scored
  m.disparity(cv::Rect(190, 0, 10, 10)).setTo(80.0f);    // no truth: not scored
  m.disparity(cv::Rect(120, 20, 20, 20)).setTo(90.0f);   // the box: not floor
  const RunRecord r = MakeRun(pair, m, MetricsOptions{});
  const double floor_px = 200 * 100 - 2000 - 400 - 1000 - 100;
  EXPECT_NEAR(r.floor_disp_coverage, 1400.0 / floor_px, 1e-12);
  EXPECT_NEAR(r.floor_disp_epe, (1000 * 0.5 + 400 * 2.0) / 1400.0, 1e-9);
  EXPECT_NEAR(r.floor_disp_bad1, 100.0 * 400 / 1400.0, 1e-9);
  EXPECT_NEAR(r.disp_coverage, 1.0, 1e-12);  // the box's own figures are unchanged
  EXPECT_NEAR(r.disp_epe, 18.0, 1e-5);

  // Means over every run with the figure, missed or not; a run without a map has none.
  RunRecord missed = r;
  missed.detected = false;
  missed.floor_disp_epe = 0.0, missed.floor_disp_coverage = 0.5;
  RunRecord none;
  const GroupStats s = ComputeStats({&r, &missed, &none});
  EXPECT_NEAR(s.floor_disp_coverage, (1400.0 / floor_px + 0.5) / 2, 1e-12);
  EXPECT_NEAR(s.floor_disp_epe, r.floor_disp_epe / 2, 1e-9);
  EXPECT_NEAR(s.box_disp_epe, 18.0, 1e-5);
  const nlohmann::json j = ToJson(s);
  EXPECT_NEAR(j["dense_disparity"]["floor"]["coverage"].get<double>(), s.floor_disp_coverage, 1e-12);

  RunTable t;
  t.AddRun(r);
  const std::string csv = RunsCsv(t);
  EXPECT_NE(csv.find("ms_render,floor_disp_epe_px,floor_disp_bad1_pct,floor_disp_coverage,floor_source\n"),
            std::string::npos);
  const size_t eol = csv.find('\n');  // every row has the header's fields (none is quoted here)
  EXPECT_EQ(std::count(csv.begin(), csv.begin() + eol, ','), std::count(csv.begin() + eol + 1, csv.end(), ','));
  EXPECT_EQ(s.disp_runs, 2);
  EXPECT_EQ(RunsFromJson(RunsJson(t), "runs.json").runs.at(0).floor_disp_bad1, r.floor_disp_bad1);
}

// The floor's source comes from the method's floor_fit stage; it goes to runs.csv (the
// last column), runs.json and back, and the report splits the errors by it.
TEST(Metrics, FloorSourceFromTheFloorStage) {
  const render::StereoPair pair = MakePair();
  pipeline::Measurement m;
  m.method = "robust";
  m.stages.push_back({"floor_fit", 1.0, {{"source", "calib"}, {"ok", false}}});
  RunRecord calib = MakeRun(pair, m, MetricsOptions{});
  EXPECT_EQ(calib.floor_source, "calib");
  m.stages.back().figures["source"] = "fitted";
  RunRecord fitted = MakeRun(pair, m, MetricsOptions{});
  EXPECT_EQ(fitted.floor_source, "fitted");
  m.stages.back().figures["source"] = "calib_updated";
  RunRecord updated = MakeRun(pair, m, MetricsOptions{});
  EXPECT_EQ(updated.floor_source, "calib_updated");
  pipeline::Measurement paper;
  paper.method = "paper";
  paper.stages.push_back({"segmentation", 1.0, {{"found", true}}});
  RunRecord none = MakeRun(pair, paper, MetricsOptions{});
  EXPECT_EQ(none.floor_source, "");

  RunTable t;
  for (RunRecord* r : {&fitted, &calib, &none, &updated}) {
    r->detected = true;
    r->meas_dim[0] = r->true_dim[0] + 0.004, r->meas_dim[1] = r->true_dim[1], r->meas_dim[2] = r->true_dim[2];
    r->sigma_dim[0] = r->sigma_dim[1] = r->sigma_dim[2] = 0.003;
    t.AddRun(*r);
  }
  const std::string csv = RunsCsv(t);
  std::vector<std::string> lines;
  for (size_t at = 0, eol; (eol = csv.find('\n', at)) != std::string::npos; at = eol + 1)
    lines.push_back(csv.substr(at, eol - at));
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_EQ(lines[0].substr(lines[0].rfind(',') + 1), "floor_source");
  EXPECT_EQ(lines[1].substr(lines[1].rfind(',') + 1), "fitted");
  EXPECT_EQ(lines[2].substr(lines[2].rfind(',') + 1), "calib");
  EXPECT_EQ(lines[3].substr(lines[3].rfind(',') + 1), "");
  EXPECT_EQ(lines[4].substr(lines[4].rfind(',') + 1), "calib_updated");
  const RunTable back = RunsFromJson(RunsJson(t), "runs.json");
  EXPECT_EQ(back.runs.at(0).floor_source, "fitted");
  EXPECT_EQ(back.runs.at(1).floor_source, "calib");
  EXPECT_EQ(back.runs.at(2).floor_source, "");
  EXPECT_EQ(back.runs.at(3).floor_source, "calib_updated");
  EXPECT_TRUE(RunsJson(t)["runs"][2]["floor_source"].is_null());

  Sweep sweep;
  sweep.name = "floor_source";
  EvalResult result;
  result.table = t;
  const std::string md = MakeReport(sweep, result, {});
  const size_t at = md.find("## The floor plane: fitted to the cloud, or calib.yml's");
  ASSERT_NE(at, std::string::npos);
  // One row per source the robust runs have; the paper run has none. Each error is 4 mm
  // on L against a 3 mm sigma: within 2 sigma, not within 1.
  EXPECT_NE(md.find("| robust | fitted | 1 | 100.0 % | 4.00 | 0.00 | 0.00 | 0.0 % / 100.0 % / 100.0 % | "
                    "100.0 % / 100.0 % / 100.0 % |", at), std::string::npos) << md.substr(at, 900);
  // The three sources in this order: fitted, calib_updated, calib.
  const size_t upd = md.find("| robust | calib_updated | 1 |", at);
  EXPECT_NE(upd, std::string::npos);
  const size_t cal = md.find("| robust | calib | 1 |", at);
  EXPECT_NE(cal, std::string::npos);
  EXPECT_GT(cal, upd);
  const std::string section = md.substr(at, md.find("\n## ", at + 1) - at);
  EXPECT_EQ(section.find("| paper |"), std::string::npos) << section;
}

TEST(Metrics, CsvHasOneRowPerRunAndFactorColumns) {
  RunTable t;
  RunRecord r;
  r.scene = "a";
  r.method = "paper";
  r.factors = {{"lighting", "dim"}, {"noise", "read2"}};
  r.true_dim[0] = 0.1, r.true_dim[1] = 0.05, r.true_dim[2] = 0.1;
  r.stage_ms = {{"segmentation", 1.5}};
  t.AddRun(r);
  r.method = "robust";
  r.stage_ms = {{"sgbm", 3.0}};
  t.AddRun(r);
  const std::string csv = RunsCsv(t);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 3);
  EXPECT_EQ(csv.rfind("scene,index,method,lighting,noise,true_length_m", 0), 0u);
  EXPECT_NE(csv.find("ms_segmentation,ms_sgbm,ms_total"), std::string::npos);
  EXPECT_NE(csv.find("a,0,paper,dim,read2,0.1,0.05,0.1"), std::string::npos);
}

// runs.json is written one run at a time (memory flat over a long sweep, issue 14): the
// same bytes as the whole document's dump.
TEST(Metrics, RunsJsonTextIsTheDocumentsDump) {
  RunTable t;
  EXPECT_EQ(RunsJsonText(t), RunsJson(t).dump(1) + "\n");
  t.base_keys = {{"camera.fx", 450.0}, {"name", "paper_box"}, {"boxes", {{"yaw", 10}}}};
  t.factor_names = {"lighting", "noise"};
  for (int i = 0; i < 3; ++i) {
    RunRecord r;
    r.scene = "s\n\"" + std::to_string(i);
    r.index = i;
    r.method = i % 2 ? "robust" : "paper";
    r.factors = {{"lighting", "dim"}, {"noise", 0.5 * i}};
    r.keys = {{"boxes[0].yaw", 10.0 * i}};
    r.true_dim[0] = 0.0985, r.true_dim[1] = 0.0475, r.true_dim[2] = 0.1198;
    r.detected = i != 1;
    r.meas_dim[0] = 0.1 + 1e-17 * i, r.meas_dim[1] = 0.05, r.meas_dim[2] = 0.12;
    r.reason = i == 1 ? "no obstacle" : "";
    r.stage_ms = {{"roi", 1.5}, {"disparity", 20.25}};
    r.total_ms = 33.3;
    t.AddRun(r);
  }
  EXPECT_EQ(RunsJsonText(t), RunsJson(t).dump(1) + "\n");
  EXPECT_EQ(RunsFromJson(nlohmann::json::parse(RunsJsonText(t)), "runs.json").runs.size(), 3u);
}

}  // namespace metrics_test
}  // namespace
}  // namespace stepover::eval
