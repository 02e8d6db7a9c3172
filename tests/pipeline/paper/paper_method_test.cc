// The paper's method end to end on rendered scenes: dimensions against truth.json,
// the no-obstacle and grey-on-grey cases, the floor-disparity formula, and the CLI.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "core/atomic_file.h"
#include "pipeline/paper/paper_method.h"
#include "tests/pipeline/paper_test_util.h"

namespace stepover::pipeline {
namespace {
namespace paper_method_test {
using namespace paper_testing;

void ExpectNoNan(const nlohmann::json& j) {
  if (j.is_number_float()) {
    EXPECT_TRUE(std::isfinite(j.get<double>()));
  } else if (j.is_structured()) {
    for (const auto& v : j) ExpectNoNan(v);
  }
}

// The floor's disparity at a pixel (eq. 8's dF) is exactly the rendered floor's.
TEST(PaperMethod, FloorDisparityMatchesRenderedFloor) {
  render::Scene s = CleanPaperBox();
  s.render.spp = 1;
  s.boxes.clear();
  const render::StereoPair p = Render(s);
  double worst = 0;
  for (int y = 100; y < p.disp0.rows; y += 37)
    for (int x = 3; x < p.disp0.cols; x += 41)
      worst = std::max(worst, std::abs(FloorDisparity(p.calib, x, y) - p.disp0.at<float>(y, x)));
  EXPECT_LT(worst, 1e-3);
}

TEST(PaperMethod, PaperBoxDimensions) {
  const render::StereoPair& p = CleanPaperBoxPair();
  PaperDetails d;
  const Measurement m = MeasurePaper(ToInput(p), PaperOptions{}, &d);
  ASSERT_EQ(m.obstacles.size(), 1u) << m.reason;
  const auto& b = p.truth.at("boxes").at(0);
  const double L = b.at("length"), W = b.at("width"), H = b.at("height");
  const Obstacle& o = m.obstacles[0];
  std::printf("paper_box: length %.4f (truth %.4f, %+.2f %%), width %.4f (%.4f, %+.2f %%), height %.4f (%.4f, %+.2f mm)\n",
              o.length, L, 100 * (o.length / L - 1), o.width, W, 100 * (o.width / W - 1), o.height, H,
              1000 * (o.height - H));
  std::printf("ratio LX:LY:LZ = %.3f : %.3f : 1, sparse %zu kp / %zu matches / %zu inliers, dense %d px\n",
              d.extents.ratio[0], d.extents.ratio[1], d.sparse.keypoints_left.size() + d.sparse.keypoints_right.size(),
              d.sparse.putative.size(), d.sparse.inliers.size(), d.dense.matched);
  EXPECT_NEAR(o.height, H, 0.003);
  EXPECT_NEAR(o.length / L, 1.0, 0.04);
  EXPECT_NEAR(o.width / W, 1.0, 0.04);
  EXPECT_GE(o.length, o.width);
  // Decision against truth.json's.
  const auto& td = p.truth.at("decision");
  EXPECT_EQ(o.decision.crossable, td.at("crossable").get<bool>());
  EXPECT_NEAR(o.decision.step_height, td.at("step_height").get<double>(), 0.004);
  EXPECT_NEAR(o.decision.step_length, td.at("step_length").get<double>(), 0.012);
  // Distance ahead to the nearest footprint corner: the truth's, from its corners.
  double near = 1e9;
  for (const auto& c : b.at("corners_world")) near = std::min(near, c.at(0).get<double>());
  EXPECT_NEAR(o.distance, near, 0.01);
  // Every stage reported, with its time.
  for (const char* st : {"segmentation", "sparse_matching", "region_growing", "height", "triangulation", "extents",
                         "decision"}) {
    ASSERT_NE(m.Stage(st), nullptr) << st;
    EXPECT_GE(m.Stage(st)->ms, 0.0);
  }
  ExpectNoNan(m.ToJson());
}

// paper_box at the scene's own settings (spp 4, read noise 1 DN, full well 6000 e-): the
// box's +/-2 grey-level texture is about as strong as the noise, which SIFT and a 5 x 5
// ZNCC on luma did not survive (no obstacle: 0 SIFT inliers, 7 % dense coverage). With
// the principal-axis grey, the 1.5 px pre-blur and the 9 x 9 growth window: measured
// L +2.7 %, W -5.0 %, H -1.4 mm; bounds with margin.
TEST(PaperMethod, PaperBoxAtSceneSettings) {
  const render::StereoPair p = Render(LoadTestScene("paper_box"));
  PaperDetails d;
  const Measurement m = MeasurePaper(ToInput(p), PaperOptions{}, &d);
  ASSERT_EQ(m.obstacles.size(), 1u) << m.reason;
  const auto& b = p.truth.at("boxes").at(0);
  const double L = b.at("length"), W = b.at("width"), H = b.at("height");
  const Obstacle& o = m.obstacles[0];
  std::printf("paper_box (spp 4, noise): length %+.2f %%, width %+.2f %%, height %+.2f mm; %zu SIFT inliers, "
              "dense %d px (coverage %.2f), %d top-edge points\n",
              100 * (o.length / L - 1), 100 * (o.width / W - 1), 1000 * (o.height - H), d.sparse.inliers.size(),
              d.dense.matched, d.dense.mask_area > 0 ? static_cast<double>(d.dense.matched) / d.dense.mask_area : 0.0,
              d.height.points);
  EXPECT_NEAR(o.height, H, 0.004);
  EXPECT_NEAR(o.length / L, 1.0, 0.08);
  EXPECT_NEAR(o.width / W, 1.0, 0.08);
  EXPECT_GE(d.dense.matched, 0.4 * d.dense.mask_area);
  EXPECT_GE(d.height.points, 30);
  ExpectNoNan(m.ToJson());
}

TEST(PaperMethod, NoBoxGivesEmptyObstaclesAndReason) {
  render::Scene s = LoadTestScene("no_box");
  s.render.spp = 2;
  const render::StereoPair p = Render(s);
  const Measurement m = MeasurePaper(ToInput(p), PaperOptions{});
  EXPECT_TRUE(m.obstacles.empty());
  EXPECT_FALSE(m.reason.empty());
  const nlohmann::json j = m.ToJson();
  EXPECT_TRUE(j.at("obstacles").is_array() && j.at("obstacles").empty());
  std::printf("no_box: reason \"%s\"\n", m.reason.c_str());
  ExpectNoNan(j);
}

// Grey box on a grey carpet: hue is undefined on both, so segmentation rests on the
// intensity fallback. Documented result: whatever it finds, no crash and no NaN; when it
// measures, the height is within 2 cm (printed for the record).
TEST(PaperMethod, GreyOnGreyIsDocumentedNotCrashing) {
  render::Scene s = LoadTestScene("carpet_grey_on_grey");
  s.render.spp = 4;
  const render::StereoPair p = Render(s);
  PaperDetails d;
  const Measurement m = MeasurePaper(ToInput(p), PaperOptions{}, &d);
  ExpectNoNan(m.ToJson());
  if (m.obstacles.empty()) {
    EXPECT_FALSE(m.reason.empty());
    std::printf("grey on grey: no obstacle: %s\n", m.reason.c_str());
  } else {
    const auto& b = p.truth.at("boxes").at(0);
    std::printf("grey on grey: IoU %.3f, L %.4f (%.4f) W %.4f (%.4f) H %.4f (%.4f)\n",
                IoU(d.seg_left.mask, GtMask(p.mask_left)), m.obstacles[0].length, b.at("length").get<double>(),
                m.obstacles[0].width, b.at("width").get<double>(), m.obstacles[0].height,
                b.at("height").get<double>());
    EXPECT_TRUE(std::isfinite(m.obstacles[0].height));
  }
}

// A broad-sweep pair (its scene as truth.json records it) measured without a rule and
// with the default options: the masks' IoU against the rendered mask, both measurements.
struct WithAndWithout {
  render::StereoPair pair;
  PaperDetails d0, d1;
  Measurement m0, m1;
  double iou0 = 0, iou1 = 0;
  double Truth(const char* axis) const { return pair.truth.at("boxes").at(0).at(axis).get<double>(); }
};
WithAndWithout MeasureWithAndWithout(const char* scene_json, const PaperOptions& without) {
  const nlohmann::json j = nlohmann::json::parse(scene_json);
  WithAndWithout r;
  r.pair = Render(render::ParseScene(j, "(" + j.at("name").get<std::string>() + ")",
                                     std::string(STEPOVER_SOURCE_DIR) + "/scenes"));
  const cv::Mat truth = GtMask(r.pair.mask_left);
  r.m0 = MeasurePaper(ToInput(r.pair), without, &r.d0);
  r.m1 = MeasurePaper(ToInput(r.pair), PaperOptions{}, &r.d1);
  r.iou0 = IoU(r.d0.seg_left.mask, truth), r.iou1 = IoU(r.d1.seg_left.mask, truth);
  std::printf("%s: IoU %.3f -> %.3f\n", j.at("name").get<std::string>().c_str(), r.iou0, r.iou1);
  return r;
}

// The broad sweep's tune pair r062: a purple checkered box on gravel under a low sun
// (12.5 deg). The mask from the bottom-centre floor patch holds the patch and misses the
// box (IoU 0.02; the width 201 mm off). The patch from a bottom corner
// (PaperOptions::seg_max_patch_fraction) is obstacle-free floor, and the box is found.
TEST(PaperMethod, AReferencePatchThatIsNotFloorIsMoved) {
  PaperOptions literal;
  literal.seg_max_patch_fraction = 0;
  const WithAndWithout r = MeasureWithAndWithout(R"json({"boxes": [{"material": {"color": [0.45, 0.1, 0.55], "texture": {"contrast": 0.3038559465037757, "rotation": 0.0, "scale": 0.031743664855648404, "type": "checker"}}, "position": [0.3879589507445833, 0.014815473576208577], "size": [0.05198639029469215, 0.1340144882631749, 0.08834533982111423], "yaw": -10.132562421639847}], "camera": {"baseline": 0.09726311807553593, "cx": 319.5, "cy": 239.5, "fx": 480.0, "fy": 480.0, "height": 480, "pitch": 39.73365006385167, "position": [0.0, 0.0, 0.7632288993871341], "roll": 0.25789211123492173, "width": 640, "yaw": 0.0}, "floor": {"center": [0.0, 0.0], "material": {"color": [0.85, 0.85, 0.83], "texture": {"contrast": 0.5, "path": "textures/gravel.png", "rotation": 38.0, "scale": 0.7941603179888237, "type": "image"}}, "size": [12.0, 12.0]}, "lights": {"ambient": {"color": [0.9, 0.95, 1.0], "radiance": 0.05479525682905227}, "sun": {"angular_diameter": 0.5, "azimuth": 159.5444467714134, "color": [1.0, 0.97, 0.92], "elevation": 12.501626401341634, "irradiance": 3.163585055359652}}, "name": "broad_0_r062", "prior": {"baseline_sigma_rel": 0.0, "camera_height_sigma": 0.0, "focal_sigma_rel": 0.0, "pitch_sigma": 0.0, "roll_sigma": 0.0}, "render": {"shadow_rays": 4, "spp": 4, "tile": 16}, "robot": {"clearance": 0.02, "foot_length": 0.12, "max_step_height": 0.15, "max_step_length": 0.3}, "seed": 253059015, "sensor": {"bit_depth": 8, "blur_sigma": 0.0, "exposure": 2.6, "gamma": "srgb", "jpeg_quality": 0, "noise": {"full_well": 0.0, "read_sigma": 0.4796703328861991}, "right_gain": 1.0}})json", literal);
  EXPECT_LT(r.iou0, 0.2);
  EXPECT_GT(r.iou1, 0.8);
  EXPECT_TRUE(r.m1.stages.front().figures.value("patch_moved", false));
  ASSERT_EQ(r.m1.obstacles.size(), 1u);
  EXPECT_NEAR(r.m1.obstacles[0].width, r.Truth("width"), 0.2 * r.Truth("width"));
  EXPECT_NEAR(r.m1.obstacles[0].height, r.Truth("height"), 0.05 * r.Truth("height"));
  if (!r.m0.obstacles.empty()) {
    EXPECT_GT(std::abs(r.m0.obstacles[0].width - r.Truth("width")), 0.1);
  }
}

// The broad sweep's tune pair r473: a green checkered box on asphalt, read noise 6 DN.
// The floor's 4 x 4 means vary by more than HT and ST, so every floor patch differs from
// itself: each patch's mask holds it (IoU below 0.1) and the extents are metres off. With
// the thresholds raised to the patch's spread (floor_spread_quantile; here the hue's
// spread reaches 180 deg: the grey floor's hue is noise, and saturation alone decides),
// the box is found.
TEST(PaperMethod, AFloorThatDiffersFromItsOwnPatchRaisesTheThresholds) {
  PaperOptions fixed;
  fixed.segmentation.floor_spread_quantile = 0;
  const WithAndWithout r = MeasureWithAndWithout(R"json({"boxes": [{"material": {"color": [0.1, 0.6, 0.15], "texture": {"contrast": 0.25968037118721776, "rotation": 0.0, "scale": 0.015495126157888573, "type": "checker"}}, "position": [1.1490481353158803, 0.03571106708246917], "size": [0.28561678079198927, 0.28318979663500715, 0.14029290558812887], "yaw": 51.50370587263305}], "camera": {"baseline": 0.06940388967855908, "cx": 639.5, "cy": 359.5, "fx": 1000.0, "fy": 1000.0, "height": 720, "pitch": 24.275931480044868, "position": [0.0, 0.0, 0.5621752902134581], "roll": -1.6757240879488595, "width": 1280, "yaw": 0.0}, "floor": {"center": [0.0, 0.0], "material": {"color": [0.62, 0.62, 0.62], "texture": {"contrast": 0.5, "path": "textures/asphalt.png", "rotation": 71.0, "scale": 0.5095385099065044, "type": "image"}}, "size": [12.0, 12.0]}, "lights": {"ambient": {"color": [0.9, 0.95, 1.0], "radiance": 0.38257557950136656}, "sun": {"angular_diameter": 0.5, "azimuth": 333.93336142323534, "color": [1.0, 0.97, 0.92], "elevation": 19.41361072193758, "irradiance": 4.182990064149571}}, "name": "broad_0_r473", "prior": {"baseline_sigma_rel": 0.0, "camera_height_sigma": 0.0, "focal_sigma_rel": 0.0, "pitch_sigma": 0.0, "roll_sigma": 0.0}, "render": {"shadow_rays": 4, "spp": 4, "tile": 16}, "robot": {"clearance": 0.02, "foot_length": 0.12, "max_step_height": 0.15, "max_step_length": 0.3}, "seed": 2440331468, "sensor": {"bit_depth": 8, "blur_sigma": 0.0, "exposure": 1.0, "gamma": "srgb", "jpeg_quality": 0, "noise": {"full_well": 4000.0, "read_sigma": 6.110814760632273}, "right_gain": 1.0}})json", fixed);
  EXPECT_LT(r.iou0, 0.1);
  EXPECT_GT(r.iou1, 0.7);
  EXPECT_GT(r.d1.seg_left.floor.hue_threshold, PaperOptions{}.segmentation.hue_threshold);
  ASSERT_EQ(r.m1.obstacles.size(), 1u);
  EXPECT_NEAR(r.m1.obstacles[0].length, r.Truth("length"), 0.1 * r.Truth("length"));
  EXPECT_NEAR(r.m1.obstacles[0].width, r.Truth("width"), 0.1 * r.Truth("width"));
  EXPECT_NEAR(r.m1.obstacles[0].height, r.Truth("height"), 0.05 * r.Truth("height"));
  if (!r.m0.obstacles.empty()) {
    EXPECT_GT(std::abs(r.m0.obstacles[0].length - r.Truth("length")), 0.5);
  }
}

// `stepover measure` on a rendered folder: measurement.json as the contract says; bad
// input exits 2 with a message naming the file.
TEST(PaperMethod, MeasureCli) {
  const std::string tmp = std::string(std::getenv("STEPOVER_TEST_TMP") ? std::getenv("STEPOVER_TEST_TMP") : "/tmp") +
                          "/paper_measure_cli";
  std::filesystem::remove_all(tmp);
  render::Scene s = CleanPaperBox();
  s.render.spp = 4;
  render::WriteStereoPair(tmp + "/pair", Render(s));
  const std::string bin = STEPOVER_BINARY;
  const std::string cmd = bin + " measure " + tmp + "/pair --method paper --quiet --threads 1 --debug " + tmp + "/dbg";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const nlohmann::json j = nlohmann::json::parse(ReadFile(tmp + "/pair/measurement.json"));
  EXPECT_EQ(j.at("method"), "paper");
  ASSERT_EQ(j.at("obstacles").size(), 1u);
  for (const char* k : {"length", "width", "height", "distance", "footprint_floor", "decision"})
    EXPECT_TRUE(j.at("obstacles")[0].contains(k)) << k;
  EXPECT_TRUE(j.at("stages").at("sparse_matching").contains("inliers"));
  EXPECT_TRUE(j.at("stages").at("segmentation").contains("ms"));
  for (const char* f : {"overlay_left.png", "matches_putative.png", "matches_ransac.png", "disparity_color.png",
                        "disparity.pfm", "cloud.ply"})
    EXPECT_TRUE(std::filesystem::exists(tmp + "/dbg/" + f)) << f;
  // --robot FILE overrides truth.json's robot: a tiny robot cannot cross.
  WriteFileAtomic(tmp + "/robot.json", R"({"max_step_height": 0.05, "max_step_length": 0.1})");
  ASSERT_EQ(std::system((bin + " measure " + tmp + "/pair --quiet --out " + tmp + "/m2.json --robot " + tmp +
                         "/robot.json").c_str()),
            0);
  EXPECT_FALSE(nlohmann::json::parse(ReadFile(tmp + "/m2.json"))["obstacles"][0]["decision"]["crossable"]);
  // Bad input: exit 2.
  WriteFileAtomic(tmp + "/robot_bad.json", R"({"max_step_hieght": 0.05})");
  const int rc2 = std::system((bin + " measure " + tmp + "/pair --quiet --robot " + tmp + "/robot_bad.json 2>/dev/null").c_str());
  EXPECT_EQ(WEXITSTATUS(rc2), 2);
  std::filesystem::remove(tmp + "/pair/right.png");
  const int rc = std::system((bin + " measure " + tmp + "/pair --quiet 2>/dev/null").c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 2);
}

}  // namespace paper_method_test
}  // namespace
}  // namespace stepover::pipeline
