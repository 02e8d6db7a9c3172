#include "eval/metrics.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <set>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/stats.h"
#include "eval/disparity_metrics.h"
#include "eval/sweep.h"

namespace stepover::eval {
using json = nlohmann::json;

namespace {

double NumberOr(const json& j, const char* key, double fallback) {
  return j.is_object() && j.contains(key) && j[key].is_number() ? j[key].get<double>() : fallback;
}

}  // namespace

int NearestTrueBox(const json& truth) {
  if (!truth.contains("boxes") || !truth["boxes"].is_array()) return -1;
  int best = -1;
  double best_z = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < truth["boxes"].size(); ++i) {
    const json& b = truth["boxes"][i];
    double z = std::numeric_limits<double>::infinity();
    if (b.contains("corners_left") && b["corners_left"].is_array())
      for (const auto& c : b["corners_left"])
        if (c.is_array() && c.size() == 3 && c[2].is_number()) z = std::min(z, c[2].get<double>());
    if (!std::isfinite(z)) z = 1e9 + static_cast<double>(i);  // no corners: keep the file order
    if (z < best_z) best_z = z, best = static_cast<int>(i);
  }
  return best;
}

namespace {

json JsonNumber(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
double FromJsonNumber(const json& j) { return j.is_number() ? j.get<double>() : NAN; }

std::string CsvEscape(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::string CsvValue(const json& v) {
  if (v.is_string()) return CsvEscape(v.get<std::string>());
  if (v.is_null()) return "";
  return CsvEscape(v.dump());
}

std::string CsvNumber(double v, int precision = 6) {
  if (!std::isfinite(v)) return "";
  std::ostringstream ss;
  ss.precision(precision);
  ss << v;
  return ss.str();
}

}  // namespace

bool RunRecord::Unsafe() const {
  if (!detected || !crossable) return false;
  return !gt_crossable || step_height < true_dim[2] + clearance;
}

json RunRecord::Lookup(const std::string& key) const {
  for (const auto& [k, v] : factors)
    if (k == key) return v;
  for (const auto& [k, v] : keys)
    if (k == key) return v;
  return nullptr;
}

void MetricsOptions::Check() const {
  if (!(sigma_d_px > 0)) throw InputError("", "sigma_d_px", "a positive disparity precision (px)");
}

RunRecord MakeRun(const render::StereoPair& pair, const pipeline::Measurement& m, const MetricsOptions& options) {
  options.Check();
  RunRecord r;
  r.method = m.method;
  const json& truth = pair.truth;
  if (truth.contains("scene") && truth["scene"].contains("name") && truth["scene"]["name"].is_string())
    r.scene = truth["scene"]["name"].get<std::string>();
  const int box = NearestTrueBox(truth);
  if (box >= 0) {
    const json& b = truth["boxes"][box];
    r.true_dim[0] = NumberOr(b, "length", NAN);
    r.true_dim[1] = NumberOr(b, "width", NAN);
    r.true_dim[2] = NumberOr(b, "height", NAN);
  }
  if (truth.contains("decision")) {
    const json& d = truth["decision"];
    r.gt_crossable = d.contains("crossable") && d["crossable"].is_boolean() && d["crossable"].get<bool>();
    r.gt_step_height = NumberOr(d, "step_height", NAN);
    r.gt_step_length = NumberOr(d, "step_length", NAN);
  }
  if (truth.contains("scene") && truth["scene"].contains("robot"))
    r.clearance = NumberOr(truth["scene"]["robot"], "clearance", 0.0);

  r.detected = !m.obstacles.empty();
  r.reason = m.reason;
  if (r.detected) {
    const pipeline::Obstacle& o = m.obstacles.front();
    r.meas_dim[0] = o.length, r.meas_dim[1] = o.width, r.meas_dim[2] = o.height;
    if (o.sigma_length) r.sigma_dim[0] = *o.sigma_length;
    if (o.sigma_width) r.sigma_dim[1] = *o.sigma_width;
    if (o.sigma_height) r.sigma_dim[2] = *o.sigma_height;
    r.crossable = o.decision.crossable;
    r.step_height = o.decision.step_height;
    r.step_length = o.decision.step_length;
  }

  // Segmentation IoU against the true box's pixels in mask_left.
  cv::Mat gt_mask;
  if (box >= 0 && !pair.mask_left.empty()) gt_mask = pair.mask_left == (box + 1);
  if (!gt_mask.empty() && !m.mask.empty() && m.mask.size() == gt_mask.size()) {
    cv::Mat mine = m.mask > 0;
    const double inter = cv::countNonZero(mine & gt_mask);
    const double uni = cv::countNonZero(mine | gt_mask);
    r.seg_iou = uni > 0 ? inter / uni : NAN;
  }

  // The sparse-matching figures (the stage that reports keypoints or matches).
  for (const auto& s : m.stages) {
    if (!s.figures.is_object() || !(s.figures.contains("keypoints") || s.figures.contains("matches"))) continue;
    r.keypoints = NumberOr(s.figures, "keypoints", NAN);
    r.matches = NumberOr(s.figures, "matches", NAN);
    r.inliers = NumberOr(s.figures, "inliers", NAN);
    break;
  }

  if (const pipeline::StageReport* f = m.Stage("floor_fit"))
    if (f->figures.is_object() && f->figures.contains("source") && f->figures["source"].is_string())
      r.floor_source = f->figures["source"].get<std::string>();

  // Dense disparity, as the Middlebury SDK scores it, in the true box's region and on the
  // visible floor: the floor's pixels that the right camera sees too (the occlusion mask,
  // when the pair has one; one of another type or size leaves the floor's figures out,
  // and LoadPairFolder refuses such a file).
  const bool have_disparity = !m.disparity.empty() && !pair.disp0.empty() && m.disparity.size() == pair.disp0.size();
  EvalDispOptions eo;
  eo.bad_thresholds = {0.5, 1.0, 2.0};
  if (have_disparity && !gt_mask.empty()) {
    const DisparityMetrics dm = EvaluateDisparity(m.disparity, pair.disp0, gt_mask, eo);
    if (dm.covered > 0) {
      r.disp_epe = dm.avgerr;
      r.disp_bad05 = dm.BadValid(0.5);
      r.disp_bad1 = dm.BadValid(1.0);
      r.disp_bad2 = dm.BadValid(2.0);
    }
    if (dm.evaluated > 0) r.disp_coverage = dm.coverage;  // no pixel of the box with truth: none
  }
  const bool occlusion_ok = pair.occlusion_left.empty() ||
                            (pair.occlusion_left.type() == CV_8UC1 && pair.occlusion_left.size() == pair.disp0.size());
  if (have_disparity && occlusion_ok && pair.mask_left.channels() == 1 && pair.mask_left.size() == pair.disp0.size()) {
    cv::Mat floor = pair.mask_left == 0;
    if (!pair.occlusion_left.empty()) floor &= pair.occlusion_left == 0;
    const DisparityMetrics dm = EvaluateDisparity(m.disparity, pair.disp0, floor, eo);
    if (dm.covered > 0) r.floor_disp_epe = dm.avgerr, r.floor_disp_bad1 = dm.BadValid(1.0);
    if (dm.evaluated > 0) r.floor_disp_coverage = dm.coverage;
  }

  // Analytic budget at the obstacle: sigma_Z = Z^2 sigma_d / (f B).
  if (!gt_mask.empty() && !pair.depth_left.empty()) {
    std::vector<float> z;
    for (int y = 0; y < gt_mask.rows; ++y) {
      const uint8_t* g = gt_mask.ptr<uint8_t>(y);
      const float* d = pair.depth_left.ptr<float>(y);
      for (int x = 0; x < gt_mask.cols; ++x)
        if (g[x] && std::isfinite(d[x])) z.push_back(d[x]);
    }
    if (!z.empty()) {
      r.obstacle_z = UpperMedianInPlace(&z);
      const double fb = pair.TrueCalib().f() * pair.TrueCalib().baseline();  // the true rig
      if (fb > 0) {
        r.sigma_z_budget = r.obstacle_z * r.obstacle_z * options.sigma_d_px / fb;
        if (std::isfinite(r.disp_epe)) r.sigma_z_epe = r.obstacle_z * r.obstacle_z * r.disp_epe / fb;
      }
    }
  }

  for (const auto& s : m.stages) r.stage_ms.emplace_back(s.name, s.ms);
  r.total_ms = m.total_ms;
  r.render_ms = pair.render_ms;
  return r;
}

GroupStats ComputeStats(const std::vector<const RunRecord*>& runs) {
  GroupStats s;
  s.n = static_cast<int>(runs.size());
  if (runs.empty()) return s;
  int correct = 0, unsafe = 0;
  std::vector<double> abs_mm[4], rel[4], sgn[4];
  int cov_n[4] = {0, 0, 0, 0}, cov_in[4][3] = {};
  double zb = 0, ze = 0, z = 0, epe = 0, iou = 0, ms = 0;
  int nzb = 0, nze = 0, nz = 0, nepe = 0, niou = 0;
  double dsum[4] = {0, 0, 0, 0};  // box coverage, box EPE, floor coverage, floor EPE
  int dn[4] = {0, 0, 0, 0};
  for (const RunRecord* r : runs) {
    correct += r->DecisionCorrect();
    unsafe += r->Unsafe();
    ms += r->total_ms;
    if (std::isfinite(r->sigma_z_budget)) zb += r->sigma_z_budget, ++nzb;
    if (std::isfinite(r->obstacle_z)) z += r->obstacle_z, ++nz;
    if (std::isfinite(r->seg_iou)) iou += r->seg_iou, ++niou;
    const double dv[4] = {r->disp_coverage, r->disp_epe, r->floor_disp_coverage, r->floor_disp_epe};
    for (int i = 0; i < 4; ++i)
      if (std::isfinite(dv[i])) dsum[i] += dv[i], ++dn[i];
    if (!r->detected) continue;
    ++s.detected;
    if (std::isfinite(r->sigma_z_epe)) ze += r->sigma_z_epe, ++nze;
    if (std::isfinite(r->disp_epe)) epe += r->disp_epe, ++nepe;
    for (int a = 0; a < 3; ++a) {
      const double e = r->ErrorMm(a), p = r->ErrorPct(a);
      if (!std::isfinite(e)) continue;
      for (int k : {a, 3}) {
        abs_mm[k].push_back(std::abs(e));
        rel[k].push_back(std::abs(p));
        sgn[k].push_back(e);
      }
      const double sigma_mm = r->sigma_dim[a] * 1000.0;
      if (!(std::isfinite(sigma_mm) && sigma_mm > 0)) continue;
      for (int k : {a, 3}) {
        ++cov_n[k];
        for (int m = 0; m < 3; ++m) cov_in[k][m] += std::abs(e) <= (m + 1) * sigma_mm;
      }
    }
  }
  for (int k = 0; k < 4; ++k) {
    s.sigma_coverage[k].n = cov_n[k];
    if (cov_n[k])
      for (int m = 0; m < 3; ++m) {
        s.sigma_coverage[k].within[m] = double(cov_in[k][m]) / cov_n[k];
        if (k < 3) s.sigma_coverage[k].interval[m] = WilsonInterval(s.sigma_coverage[k].within[m], cov_n[k]);
      }
  }
  s.detection_rate = double(s.detected) / s.n;
  s.decision_accuracy = double(correct) / s.n;
  s.unsafe_rate = double(unsafe) / s.n;
  for (int k = 0; k < 4; ++k) {
    AxisStats& a = s.axis[k];
    a.n = static_cast<int>(abs_mm[k].size());
    if (a.n == 0) continue;
    double sum = 0, sum_rel = 0, sum_sgn = 0, sum_sq = 0;
    for (size_t i = 0; i < abs_mm[k].size(); ++i)
      sum += abs_mm[k][i], sum_rel += rel[k][i], sum_sgn += sgn[k][i], sum_sq += sgn[k][i] * sgn[k][i];
    a.abs_mean = sum / a.n;
    a.rel_mean = sum_rel / a.n;
    a.signed_mean = sum_sgn / a.n;
    a.rms = std::sqrt(sum_sq / a.n);
    a.abs_p95 = Percentile(abs_mm[k], 95);
    a.rel_p95 = Percentile(rel[k], 95);
    a.abs_max = *std::max_element(abs_mm[k].begin(), abs_mm[k].end());
    a.rel_max = *std::max_element(rel[k].begin(), rel[k].end());
  }
  if (nzb) s.sigma_z_budget_mm = zb / nzb * 1000.0;
  if (nze) s.sigma_z_epe_mm = ze / nze * 1000.0;
  if (nz) s.obstacle_z = z / nz;
  if (nepe) s.disp_epe = epe / nepe;
  if (niou) s.seg_iou = iou / niou;
  s.disp_runs = std::max(dn[0], dn[2]);
  double* dmean[4] = {&s.box_disp_coverage, &s.box_disp_epe, &s.floor_disp_coverage, &s.floor_disp_epe};
  for (int i = 0; i < 4; ++i)
    if (dn[i]) *dmean[i] = dsum[i] / dn[i];
  s.ms_mean = ms / s.n;
  return s;
}

json ToJson(const GroupStats& s) {
  json j;
  j["n"] = s.n;
  j["detected"] = s.detected;
  j["detection_rate"] = JsonNumber(s.detection_rate);
  j["decision_accuracy"] = JsonNumber(s.decision_accuracy);
  j["unsafe_rate"] = JsonNumber(s.unsafe_rate);
  const char* names[4] = {"length", "width", "height", "all"};
  json abs_mm, rel;
  for (int k = 0; k < 4; ++k) {
    const AxisStats& a = s.axis[k];
    abs_mm[names[k]] = {{"n", a.n}, {"mean", JsonNumber(a.abs_mean)}, {"p95", JsonNumber(a.abs_p95)},
                        {"max", JsonNumber(a.abs_max)}, {"signed_mean", JsonNumber(a.signed_mean)},
                        {"rms", JsonNumber(a.rms)}};
    rel[names[k]] = {{"n", a.n}, {"mean", JsonNumber(a.rel_mean)}, {"p95", JsonNumber(a.rel_p95)},
                     {"max", JsonNumber(a.rel_max)}};
  }
  j["abs_error_mm"] = abs_mm;
  j["rel_error_pct"] = rel;
  json cov;
  for (int k = 0; k < 4; ++k) {
    const SigmaCoverage& c = s.sigma_coverage[k];
    cov[names[k]] = {{"n", c.n}, {"within_1_sigma", JsonNumber(c.within[0])},
                     {"within_2_sigma", JsonNumber(c.within[1])}, {"within_3_sigma", JsonNumber(c.within[2])}};
    if (k < 3) {
      json iv;
      for (int m = 0; m < 3; ++m)
        iv["within_" + std::to_string(m + 1) + "_sigma"] = {JsonNumber(c.interval[m].lo), JsonNumber(c.interval[m].hi)};
      cov[names[k]]["interval_95"] = iv;
    }
  }
  j["sigma_coverage"] = cov;
  j["sigma_z_budget_mm"] = JsonNumber(s.sigma_z_budget_mm);
  j["sigma_z_from_epe_mm"] = JsonNumber(s.sigma_z_epe_mm);
  j["obstacle_z_m"] = JsonNumber(s.obstacle_z);
  j["disparity_epe_px"] = JsonNumber(s.disp_epe);
  j["segmentation_iou"] = JsonNumber(s.seg_iou);
  j["dense_disparity"] = {{"runs", s.disp_runs},
                          {"box", {{"coverage", JsonNumber(s.box_disp_coverage)}, {"epe_px", JsonNumber(s.box_disp_epe)}}},
                          {"floor", {{"coverage", JsonNumber(s.floor_disp_coverage)}, {"epe_px", JsonNumber(s.floor_disp_epe)}}}};
  j["ms_per_pair"] = JsonNumber(s.ms_mean);
  return j;
}

bool MetricValue(const GroupStats& s, const std::string& metric, const std::string& axis, double& value,
                 Interval* interval) {
  // The rates are proportions of every run of the group.
  for (const auto& [name, rate] : {std::pair<const char*, double>{"detection_rate", s.detection_rate},
                                   {"decision_accuracy", s.decision_accuracy}, {"unsafe_rate", s.unsafe_rate}})
    if (metric == name) {
      if (interval) *interval = WilsonInterval(rate, s.n);
      return value = rate, true;
    }
  int k = -1;
  const char* names[4] = {"length", "width", "height", "all"};
  for (int i = 0; i < 4; ++i)
    if (axis == names[i]) k = i;
  if (k < 0) return false;
  const AxisStats& a = s.axis[k];
  if (metric == "abs_error_mm.mean") return value = a.abs_mean, true;
  if (metric == "abs_error_mm.p95") return value = a.abs_p95, true;
  if (metric == "abs_error_mm.max") return value = a.abs_max, true;
  if (metric == "rel_error_pct.mean") return value = a.rel_mean, true;
  if (metric == "rel_error_pct.p95") return value = a.rel_p95, true;
  if (metric == "rel_error_pct.max") return value = a.rel_max, true;
  for (int m = 0; m < 3; ++m)
    if (metric == "sigma_coverage." + std::to_string(m + 1)) {
      if (interval) *interval = s.sigma_coverage[k].interval[m];  // none for "all"
      return value = s.sigma_coverage[k].within[m], true;
    }
  return false;
}

Interval WilsonInterval(double p, int n, double z) {
  if (n <= 0 || !std::isfinite(p)) return {};
  const double z2n = z * z / n, centre = (p + z2n / 2) / (1 + z2n);
  const double half = z * std::sqrt(p * (1 - p) / n + z2n / (4.0 * n)) / (1 + z2n);
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

void RunTable::AddRun(RunRecord run) {
  for (const auto& [k, v] : run.factors)
    if (std::find(factor_names.begin(), factor_names.end(), k) == factor_names.end()) factor_names.push_back(k);
  runs.push_back(std::move(run));
}

std::vector<std::string> RunTable::StageNames() const {
  std::vector<std::string> names;
  for (const auto& r : runs)
    for (const auto& [n, ms] : r.stage_ms)
      if (std::find(names.begin(), names.end(), n) == names.end()) names.push_back(n);
  return names;
}

std::string RunsCsv(const RunTable& t) {
  std::ostringstream out;
  const std::vector<std::string> stages = t.StageNames();
  out << "scene,index,method";
  for (const auto& f : t.factor_names) out << "," << CsvEscape(f);
  out << ",true_length_m,true_width_m,true_height_m,meas_length_m,meas_width_m,meas_height_m"
         ",err_length_mm,err_width_mm,err_height_mm,err_length_pct,err_width_pct,err_height_pct"
         ",sigma_length_m,sigma_width_m,sigma_height_m,detected,reason"
         ",crossable,step_height_m,step_length_m,gt_crossable,gt_step_height_m,gt_step_length_m,decision_correct,unsafe"
         ",seg_iou,keypoints,matches,inliers,disp_epe_px,disp_bad05_pct,disp_bad1_pct,disp_bad2_pct,disp_coverage"
         ",obstacle_z_m,sigma_z_budget_mm,sigma_z_from_epe_mm";
  for (const auto& s : stages) out << ",ms_" << CsvEscape(s);
  out << ",ms_total,ms_render,floor_disp_epe_px,floor_disp_bad1_pct,floor_disp_coverage,floor_source\n";
  for (const auto& r : t.runs) {
    out << CsvEscape(r.scene) << "," << r.index << "," << r.method;
    for (const auto& f : t.factor_names) out << "," << CsvValue(r.Lookup(f));
    for (double v : r.true_dim) out << "," << CsvNumber(v, 8);
    for (double v : r.meas_dim) out << "," << CsvNumber(v, 8);
    for (int a = 0; a < 3; ++a) out << "," << CsvNumber(r.detected ? r.ErrorMm(a) : NAN);
    for (int a = 0; a < 3; ++a) out << "," << CsvNumber(r.detected ? r.ErrorPct(a) : NAN);
    for (double v : r.sigma_dim) out << "," << CsvNumber(v);
    out << "," << (r.detected ? 1 : 0) << "," << CsvEscape(r.reason);
    out << "," << (r.detected ? (r.crossable ? "1" : "0") : "") << "," << CsvNumber(r.step_height) << ","
        << CsvNumber(r.step_length);
    out << "," << (r.gt_crossable ? 1 : 0) << "," << CsvNumber(r.gt_step_height) << "," << CsvNumber(r.gt_step_length);
    out << "," << (r.DecisionCorrect() ? 1 : 0) << "," << (r.Unsafe() ? 1 : 0);
    for (double v : {r.seg_iou, r.keypoints, r.matches, r.inliers, r.disp_epe, r.disp_bad05, r.disp_bad1, r.disp_bad2,
                     r.disp_coverage, r.obstacle_z})
      out << "," << CsvNumber(v);
    out << "," << CsvNumber(r.sigma_z_budget * 1000.0) << "," << CsvNumber(r.sigma_z_epe * 1000.0);
    for (const auto& s : stages) {
      double ms = NAN;
      for (const auto& [n, v] : r.stage_ms)
        if (n == s) ms = v;
      out << "," << CsvNumber(ms, 4);
    }
    out << "," << CsvNumber(r.total_ms, 4) << "," << CsvNumber(r.render_ms, 4);
    for (double v : {r.floor_disp_epe, r.floor_disp_bad1, r.floor_disp_coverage}) out << "," << CsvNumber(v);
    out << "," << CsvEscape(r.floor_source) << "\n";
  }
  return out.str();
}

namespace {
// One run as runs.json holds it.
json RunJson(const RunRecord& r) {
  {
    json o;
    o["scene"] = r.scene;
    o["index"] = r.index;
    o["method"] = r.method;
    json f = json::object(), k = json::object();
    for (const auto& [n, v] : r.factors) f[n] = v;
    for (const auto& [n, v] : r.keys) k[n] = v;
    o["factors"] = f;
    o["keys"] = k;
    o["true"] = {JsonNumber(r.true_dim[0]), JsonNumber(r.true_dim[1]), JsonNumber(r.true_dim[2])};
    o["measured"] = {JsonNumber(r.meas_dim[0]), JsonNumber(r.meas_dim[1]), JsonNumber(r.meas_dim[2])};
    o["sigma"] = {JsonNumber(r.sigma_dim[0]), JsonNumber(r.sigma_dim[1]), JsonNumber(r.sigma_dim[2])};
    o["gt_crossable"] = r.gt_crossable;
    o["gt_step_height"] = JsonNumber(r.gt_step_height);
    o["gt_step_length"] = JsonNumber(r.gt_step_length);
    o["clearance"] = r.clearance;
    o["detected"] = r.detected;
    o["reason"] = r.reason;
    o["crossable"] = r.crossable;
    o["step_height"] = JsonNumber(r.step_height);
    o["step_length"] = JsonNumber(r.step_length);
    o["seg_iou"] = JsonNumber(r.seg_iou);
    o["keypoints"] = JsonNumber(r.keypoints);
    o["matches"] = JsonNumber(r.matches);
    o["inliers"] = JsonNumber(r.inliers);
    o["disp_epe"] = JsonNumber(r.disp_epe);
    o["disp_bad05"] = JsonNumber(r.disp_bad05);
    o["disp_bad1"] = JsonNumber(r.disp_bad1);
    o["disp_bad2"] = JsonNumber(r.disp_bad2);
    o["disp_coverage"] = JsonNumber(r.disp_coverage);
    o["floor_disp_epe"] = JsonNumber(r.floor_disp_epe);
    o["floor_disp_bad1"] = JsonNumber(r.floor_disp_bad1);
    o["floor_disp_coverage"] = JsonNumber(r.floor_disp_coverage);
    o["floor_source"] = r.floor_source.empty() ? json() : json(r.floor_source);
    o["obstacle_z"] = JsonNumber(r.obstacle_z);
    o["sigma_z_budget"] = JsonNumber(r.sigma_z_budget);
    o["sigma_z_epe"] = JsonNumber(r.sigma_z_epe);
    json st = json::array();
    for (const auto& [n, ms] : r.stage_ms) st.push_back({n, ms});
    o["stage_ms"] = st;
    o["total_ms"] = r.total_ms;
    o["render_ms"] = r.render_ms;
    return o;
  }
}

// `text` (a dump with indent 1) moved `depth` levels in.
std::string Indented(const std::string& text, int depth) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    out += c;
    if (c == '\n') out.append(static_cast<size_t>(depth), ' ');
  }
  return out;
}
}  // namespace

json RunsJson(const RunTable& t) {
  json j;
  j["factor_names"] = t.factor_names;
  j["base_keys"] = t.base_keys.is_null() ? json::object() : t.base_keys;
  json runs = json::array();
  for (const auto& r : t.runs) runs.push_back(RunJson(r));
  j["runs"] = runs;
  return j;
}

std::string RunsJsonText(const RunTable& t) {
  // The keys in the order json's objects keep them (sorted), each run dumped alone: a
  // long sweep's runs never exist as one document in memory.
  std::string out = "{\n \"base_keys\": ";
  out += Indented((t.base_keys.is_null() ? json::object() : t.base_keys).dump(1), 1);
  out += ",\n \"factor_names\": " + Indented(json(t.factor_names).dump(1), 1) + ",\n \"runs\": ";
  if (t.runs.empty()) {
    out += "[]";
  } else {
    out += "[";
    for (size_t i = 0; i < t.runs.size(); ++i) out += (i ? ",\n  " : "\n  ") + Indented(RunJson(t.runs[i]).dump(1), 2);
    out += "\n ]";
  }
  return out + "\n}\n";
}

RunTable RunsFromJson(const json& j, const std::string& file) {
  RunTable t;
  if (!j.is_object() || !j.contains("runs") || !j["runs"].is_array())
    throw InputError(file, "runs", "a list of runs (the runs.json that stepover eval writes)");
  if (j.contains("base_keys") && j["base_keys"].is_object()) t.base_keys = j["base_keys"];
  if (j.contains("factor_names") && j["factor_names"].is_array())
    for (const auto& f : j["factor_names"])
      if (f.is_string()) t.factor_names.push_back(f.get<std::string>());
  for (size_t i = 0; i < j["runs"].size(); ++i) {
    const json& o = j["runs"][i];
    const std::string key = "runs[" + std::to_string(i) + "]";
    auto need = [&](const char* k, bool (json::*is)() const noexcept) {
      if (!o.is_object() || !o.contains(k) || !(o[k].*is)()) throw InputError(file, key + "." + k, "present with the right type");
    };
    need("method", &json::is_string);
    need("detected", &json::is_boolean);
    need("true", &json::is_array);
    need("measured", &json::is_array);
    // Optional keys: absent, or of the type runs.json writes (json::value() would throw
    // a type_error, and an out-of-range index would not fit an int).
    auto optional = [&](const char* k, bool (json::*is)() const noexcept, const char* what) {
      if (o.contains(k) && !(o[k].*is)()) throw InputError(file, key + "." + k, what);
    };
    optional("scene", &json::is_string, "a string");
    optional("reason", &json::is_string, "a string");
    for (const char* k : {"gt_crossable", "crossable"}) optional(k, &json::is_boolean, "true or false");
    if (o.contains("index") && !(o["index"].is_number_integer() && o["index"].get<int64_t>() >= 0 &&
                                 o["index"].get<int64_t>() <= INT32_MAX))
      throw InputError(file, key + ".index", "a scene index (an integer in [0, 2^31))");
    RunRecord r;
    r.scene = o.value("scene", "");
    r.index = o.value("index", 0);
    r.method = o["method"].get<std::string>();
    if (o.contains("factors") && o["factors"].is_object())
      for (auto it = o["factors"].begin(); it != o["factors"].end(); ++it) r.factors.emplace_back(it.key(), it.value());
    if (o.contains("keys") && o["keys"].is_object())
      for (auto it = o["keys"].begin(); it != o["keys"].end(); ++it) r.keys.emplace_back(it.key(), it.value());
    if (o["true"].size() != 3 || o["measured"].size() != 3) throw InputError(file, key + ".true", "3 numbers");
    for (int a = 0; a < 3; ++a) {
      r.true_dim[a] = FromJsonNumber(o["true"][a]);
      r.meas_dim[a] = FromJsonNumber(o["measured"][a]);
      if (o.contains("sigma") && o["sigma"].is_array() && o["sigma"].size() == 3) r.sigma_dim[a] = FromJsonNumber(o["sigma"][a]);
    }
    r.gt_crossable = o.value("gt_crossable", false);
    r.gt_step_height = FromJsonNumber(o.value("gt_step_height", json()));
    r.gt_step_length = FromJsonNumber(o.value("gt_step_length", json()));
    r.clearance = FromJsonNumber(o.value("clearance", json(0.0)));
    r.detected = o["detected"].get<bool>();
    r.reason = o.value("reason", "");
    r.crossable = o.value("crossable", false);
    r.step_height = FromJsonNumber(o.value("step_height", json()));
    r.step_length = FromJsonNumber(o.value("step_length", json()));
    r.seg_iou = FromJsonNumber(o.value("seg_iou", json()));
    r.keypoints = FromJsonNumber(o.value("keypoints", json()));
    r.matches = FromJsonNumber(o.value("matches", json()));
    r.inliers = FromJsonNumber(o.value("inliers", json()));
    r.disp_epe = FromJsonNumber(o.value("disp_epe", json()));
    r.disp_bad05 = FromJsonNumber(o.value("disp_bad05", json()));
    r.disp_bad1 = FromJsonNumber(o.value("disp_bad1", json()));
    r.disp_bad2 = FromJsonNumber(o.value("disp_bad2", json()));
    r.disp_coverage = FromJsonNumber(o.value("disp_coverage", json()));
    r.floor_disp_epe = FromJsonNumber(o.value("floor_disp_epe", json()));
    r.floor_disp_bad1 = FromJsonNumber(o.value("floor_disp_bad1", json()));
    r.floor_disp_coverage = FromJsonNumber(o.value("floor_disp_coverage", json()));
    if (o.contains("floor_source") && o["floor_source"].is_string()) r.floor_source = o["floor_source"].get<std::string>();
    r.obstacle_z = FromJsonNumber(o.value("obstacle_z", json()));
    r.sigma_z_budget = FromJsonNumber(o.value("sigma_z_budget", json()));
    r.sigma_z_epe = FromJsonNumber(o.value("sigma_z_epe", json()));
    if (o.contains("stage_ms") && o["stage_ms"].is_array())
      for (const auto& s : o["stage_ms"])
        if (s.is_array() && s.size() == 2 && s[0].is_string() && s[1].is_number())
          r.stage_ms.emplace_back(s[0].get<std::string>(), s[1].get<double>());
    r.total_ms = FromJsonNumber(o.value("total_ms", json(0.0)));
    r.render_ms = FromJsonNumber(o.value("render_ms", json(0.0)));
    if (r.detected)
      for (int a = 0; a < 3; ++a)
        if (!std::isfinite(r.meas_dim[a])) throw InputError(file, key + ".measured", "finite numbers for a detected run");
    for (int a = 0; a < 3; ++a)
      if (!(r.true_dim[a] > 0)) throw InputError(file, key + ".true", "positive true dimensions");
    t.AddRun(std::move(r));
  }
  return t;
}

}  // namespace stepover::eval
