// The robust method on the paper's box (issue 4): each of length, width, height within
// 2 mm of the truth on a clean render, the reported 1-sigma finite and the error within
// 3 sigma; within 4 mm with read noise 4 DN and JPEG 80.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "tests/pipeline/robust_test_util.h"

namespace stepover::pipeline {
namespace {
namespace robust_box_test {

using testing::InputFromPair;
using testing::LoadRepoScene;
using testing::Render;
using testing::TruthOf;

void ExpectBox(const Measurement& m, const testing::TruthBox& t, double tol, bool check_sigma) {
  ASSERT_EQ(m.obstacles.size(), 1u) << m.reason;
  const Obstacle& o = m.obstacles[0];
  EXPECT_GE(o.length, o.width);
  const double got[3] = {o.length, o.width, o.height}, want[3] = {t.length, t.width, t.height};
  const std::optional<double> sig[3] = {o.sigma_length, o.sigma_width, o.sigma_height};
  const char* axis[3] = {"length", "width", "height"};
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(got[k], want[k], tol) << axis[k];
    if (!check_sigma) continue;
    ASSERT_TRUE(sig[k].has_value()) << axis[k];
    EXPECT_TRUE(std::isfinite(*sig[k]) && *sig[k] > 0) << axis[k];
    EXPECT_LE(std::abs(got[k] - want[k]), 3 * *sig[k]) << axis[k] << ": error beyond 3 sigma (" << *sig[k] << ")";
  }
  // The JSON carries the sigmas and no NaN.
  const std::string json = m.ToJson().dump();
  EXPECT_EQ(json.find("NaN"), std::string::npos);
  EXPECT_EQ(json.find("null"), std::string::npos) << json;
}

TEST(RobustBox, CleanPaperBoxWithin2mm) {
  const render::StereoPair pair = Render(LoadRepoScene("paper_box", 4));
  RobustOptions options;
  RobustDetails details;
  const Measurement m = MeasureRobust(InputFromPair(pair), options, &details);
  ExpectBox(m, TruthOf(pair), 0.002, true);
  // Every stage reports its time.
  for (const char* s : {"roi", "sgbm", "point_cloud", "floor_fit", "cluster", "box_fit", "decision"}) {
    ASSERT_NE(m.Stage(s), nullptr) << s;
    EXPECT_GE(m.Stage(s)->ms, 0) << s;
  }
  EXPECT_GT(details.box.silhouette_points, 100);
  // The decision is the core rule applied to the measured box's upper bound
  // (decision_sigmas_height x the height's 1-sigma, decision_sigmas x the extent's), and
  // that bound covers the true height.
  const Obstacle& o = m.obstacles[0];
  ASSERT_TRUE(o.sigma_height.has_value());
  const double k = options.decision_sigmas, kh = options.decision_sigmas_height;
  const Decision d = Decide(options.robot, o.height + kh * *o.sigma_height,
                            o.extent_along_walk + k * std::max(*o.sigma_length, *o.sigma_width));
  EXPECT_EQ(o.decision.crossable, d.crossable);
  EXPECT_NEAR(o.decision.step_height, d.step_height, 1e-12);
  EXPECT_NEAR(o.decision.step_length, d.step_length, 1e-12);
  EXPECT_GE(o.decision.step_height, TruthOf(pair).height + options.robot.clearance);
  // Distance ahead and extent against the truth (footprint from the fitted floor).
  const auto& tb = pair.truth.at("boxes").at(0);
  EXPECT_NEAR(o.distance, tb.at("distance_ahead").get<double>(), 0.004);
  EXPECT_NEAR(o.extent_along_walk, tb.at("extent_along_walk").get<double>(), 0.004);
}

// The box's shadow lies on the segmentation's floor patch (bottom centre) on a plain floor:
// the broad sweep's tune pair r359, as rendered there. Its obstacle mask held the patch;
// redone from the bottom-left patch, length, width and height are within 3 mm. With the
// redo off (a fraction no mask exceeds) the length is more than 10 mm off.
TEST(RobustBox, ASegmentationHoldingItsFloorPatchIsRedone) {
  const nlohmann::json j = nlohmann::json::parse(R"json({"boxes": [{"material": {"color": [0.9, 0.38, 0.04], "texture": {"contrast": 0.5, "rotation": 0.0, "scale": 0.1, "type": "none"}}, "position": [0.6892395867216703, -0.02009480259416021], "size": [0.1311276187536636, 0.21474483322267188, 0.2335430772895848], "yaw": -86.43740326573358}], "camera": {"baseline": 0.12227722240107784, "cx": 319.5, "cy": 239.5, "fx": 480.0, "fy": 480.0, "height": 480, "pitch": 25.98083057070656, "position": [0.0, 0.0, 0.6824792438358731], "roll": -1.5805343041216324, "width": 640, "yaw": 0.0}, "floor": {"center": [0.0, 0.0], "material": {"color": [0.4, 0.4, 0.41], "texture": {"contrast": 0.5, "rotation": 0.0, "scale": 0.1, "type": "none"}}, "size": [12.0, 12.0]}, "lights": {"ambient": {"color": [0.9, 0.95, 1.0], "radiance": 0.3511110487740922}, "sun": {"angular_diameter": 0.5, "azimuth": 358.91156585679676, "color": [1.0, 0.97, 0.92], "elevation": 59.54524922878075, "irradiance": 4.993745701262975}}, "name": "broad_0_r359", "prior": {"baseline_sigma_rel": 0.0, "camera_height_sigma": 0.003, "focal_sigma_rel": 0.0, "pitch_sigma": 0.3, "roll_sigma": 0.3}, "render": {"shadow_rays": 4, "spp": 4, "tile": 16}, "robot": {"clearance": 0.02, "foot_length": 0.12, "max_step_height": 0.15, "max_step_length": 0.3}, "seed": 2629686206, "sensor": {"bit_depth": 8, "blur_sigma": 0.0, "exposure": 1.0, "gamma": "srgb", "jpeg_quality": 0, "noise": {"full_well": 0.0, "read_sigma": 0.809952742107915}, "right_gain": 1.0}})json");
  const render::StereoPair pair = Render(render::ParseScene(j, "(broad_0_r359)", "."));
  RobustOptions options;
  const Measurement m = MeasureRobust(InputFromPair(pair), options);
  const auto* roi = m.Stage("roi");
  ASSERT_NE(roi, nullptr);
  EXPECT_TRUE(roi->figures.at("segmentation").value("patch_moved", false));
  ExpectBox(m, TruthOf(pair), 0.003, true);
  options.seg_max_patch_fraction = 1.0;
  const Measurement before = MeasureRobust(InputFromPair(pair), options);
  ASSERT_EQ(before.obstacles.size(), 1u) << before.reason;
  EXPECT_FALSE(before.Stage("roi")->figures.at("segmentation").value("patch_moved", false));
  EXPECT_GT(std::abs(before.obstacles[0].length - TruthOf(pair).length), 0.010);
}

// An orange plain box on gravel, clean: the broad sweep's tune pair r240, as rendered
// there. The segmentation's nearest component is a dark stone before the box; the box's
// faces give no disparity, so the geometric region is its outline's fragments and the box
// fitted to it leaves it far off. The segmentation's component over that region (the box)
// explains its outline over twice as well: within 3 mm per axis (88 mm off in width without).
TEST(RobustBox, TheSegmentationsComponentOverTheGeometricRegion) {
  const nlohmann::json j = nlohmann::json::parse(R"json({"boxes": [{"material": {"color": [0.9, 0.38, 0.04], "texture": {"contrast": 0.5, "rotation": 0.0, "scale": 0.1, "type": "none"}}, "position": [0.7602857579015578, -0.05658136576507067], "size": [0.29785299986187386, 0.2094452312456521, 0.2446704747736286], "yaw": 29.27263831558409}], "camera": {"baseline": 0.08806454156881174, "cx": 639.5, "cy": 359.5, "fx": 1300.0, "fy": 1300.0, "height": 720, "pitch": 33.4881029564842, "position": [0.0, 0.0, 0.5796403596586786], "roll": 0.3289146639230043, "width": 1280, "yaw": 0.0}, "floor": {"center": [0.0, 0.0], "material": {"color": [0.55, 0.5, 0.42], "texture": {"contrast": 0.5, "path": "textures/gravel.png", "rotation": 84.0, "scale": 0.7441775869957783, "type": "image"}}, "size": [12.0, 12.0]}, "lights": {"ambient": {"color": [0.9, 0.95, 1.0], "radiance": 0.2816608710136746}, "sun": {"angular_diameter": 0.5, "azimuth": 302.50924025290476, "color": [1.0, 0.97, 0.92], "elevation": 69.22609953919778, "irradiance": 4.877174983415774}}, "name": "broad_0_r240", "prior": {"baseline_sigma_rel": 0.0, "camera_height_sigma": 0.003, "focal_sigma_rel": 0.0, "pitch_sigma": 0.3, "roll_sigma": 0.3}, "render": {"shadow_rays": 4, "spp": 4, "tile": 16}, "robot": {"clearance": 0.02, "foot_length": 0.12, "max_step_height": 0.15, "max_step_length": 0.3}, "seed": 3771602344, "sensor": {"bit_depth": 8, "blur_sigma": 0.0, "exposure": 1.7, "gamma": "srgb", "jpeg_quality": 0, "noise": {"full_well": 0.0, "read_sigma": 0.5016558023963027}, "right_gain": 1.0}})json");
  const render::StereoPair pair =
      Render(render::ParseScene(j, "(broad_0_r240)", std::string(STEPOVER_SOURCE_DIR) + "/scenes"));
  const Measurement m = MeasureRobust(InputFromPair(pair), RobustOptions{});
  ExpectBox(m, TruthOf(pair), 0.003, true);
  const auto* fit = m.Stage("box_fit");
  ASSERT_NE(fit, nullptr);
  ASSERT_TRUE(fit->figures.contains("segmentation_overlapping"));
  const auto* geometric = m.Stage("box_fit_geometry");
  ASSERT_NE(geometric, nullptr);
  const double rms = fit->figures.at("silhouette_rms_px").get<double>();
  EXPECT_LT(2 * rms, geometric->figures.at("silhouette_rms_px").get<double>());
}

// A plain olive box on concrete, dim, read noise 3.8 DN (the broad tune half's r189): its
// faces give no disparity, only its vertical edges do, and the geometric cluster holds the
// near one. The region bridges to the far one across the face, where no floor is seen;
// without the bridge (off by default, RobustOptions::bridge_max_floor_frac) the width is
// off by 19 mm. Length and width within 3 mm; the height within 10 mm only: a bridged fit's
// top rests on outline edges, the reason the bridge is off (results/accuracy.md), and here
// it lands 0.2 mm off with gcc's build, 8.8 mm low with clang's (the sanitizer pass).
TEST(RobustBox, APlainFaceIsBridgedBetweenItsEdges) {
  const nlohmann::json j = nlohmann::json::parse(R"json({"boxes": [{"material": {"color": [0.4, 0.42, 0.25], "texture": {"contrast": 0.5, "rotation": 0.0, "scale": 0.1, "type": "none"}}, "position": [1.1319283922593952, -0.009282094448588463], "size": [0.17324946836007024, 0.06359234479745783, 0.10628420353326717], "yaw": 59.664442955181585}], "camera": {"baseline": 0.06121711232893366, "cx": 319.5, "cy": 239.5, "fx": 600.0, "fy": 600.0, "height": 480, "pitch": 27.682088024445882, "position": [0.0, 0.0, 0.45353015506001976], "roll": 1.198267530526509, "width": 640, "yaw": 0.0}, "floor": {"center": [0.0, 0.0], "material": {"color": [0.4, 0.4, 0.41], "texture": {"contrast": 0.5, "path": "textures/concrete.png", "rotation": 27.0, "scale": 0.4265948931519367, "type": "image"}}, "size": [12.0, 12.0]}, "lights": {"ambient": {"color": [0.9, 0.95, 1.0], "radiance": 0.0832030819885797}, "sun": {"angular_diameter": 0.5, "azimuth": 166.7977186136372, "color": [1.0, 0.97, 0.92], "elevation": 35.718860459446695, "irradiance": 1.2285507521436716}}, "name": "broad_0_r189", "prior": {"baseline_sigma_rel": 0.0, "camera_height_sigma": 0.0, "focal_sigma_rel": 0.0, "pitch_sigma": 0.0, "roll_sigma": 0.0}, "render": {"shadow_rays": 4, "spp": 4, "tile": 16}, "robot": {"clearance": 0.02, "foot_length": 0.12, "max_step_height": 0.15, "max_step_length": 0.3}, "seed": 4181874869, "sensor": {"bit_depth": 8, "blur_sigma": 0.0, "exposure": 1.0, "gamma": "srgb", "jpeg_quality": 0, "noise": {"full_well": 6000.0, "read_sigma": 3.8414955902728547}, "right_gain": 1.0}})json");
  const render::StereoPair pair =
      Render(render::ParseScene(j, "(broad_0_r189)", std::string(STEPOVER_SOURCE_DIR) + "/scenes"));
  RobustOptions bridged;
  bridged.bridge_max_floor_frac = 0.05;
  const Measurement m = MeasureRobust(InputFromPair(pair), bridged);
  ASSERT_EQ(m.obstacles.size(), 1u) << m.reason;
  const testing::TruthBox truth = TruthOf(pair);
  EXPECT_NEAR(m.obstacles[0].length, truth.length, 0.003);
  EXPECT_NEAR(m.obstacles[0].width, truth.width, 0.003);
  EXPECT_NEAR(m.obstacles[0].height, truth.height, 0.010);
  const auto* cluster = m.Stage("cluster");
  ASSERT_NE(cluster, nullptr);
  EXPECT_GE(cluster->figures.at("bridged").get<int>(), 1);
  const Measurement unbridged = MeasureRobust(InputFromPair(pair), RobustOptions{});
  ASSERT_EQ(unbridged.obstacles.size(), 1u) << unbridged.reason;
  EXPECT_GT(std::abs(unbridged.obstacles[0].width - truth.width), 0.010);
}

TEST(RobustBox, NoisyJpegPaperBoxWithin4mm) {
  render::Scene s = LoadRepoScene("paper_box", 4);
  s.sensor.read_sigma = 4.0;
  s.sensor.jpeg_quality = 80;
  const render::StereoPair pair = Render(s);
  const Measurement m = MeasureRobust(InputFromPair(pair), RobustOptions{});
  ExpectBox(m, TruthOf(pair), 0.004, false);
}

// paper_box: the start turned 45 deg from the points' rectangle is abandoned early (its
// cost stays over twice the first fit's), and that changes nothing: the same box, to the
// bit, as when it runs to the end.
TEST(RobustBox, AnAbandonedDiagonalStartChangesNothing) {
  const render::StereoPair pair = Render(LoadRepoScene("paper_box", 4));
  RobustDetails d;
  const Measurement m = MeasureRobust(InputFromPair(pair), RobustOptions{}, &d);
  ASSERT_EQ(m.obstacles.size(), 1u) << m.reason;
  EXPECT_TRUE(d.box.diagonal_abandoned);
  EXPECT_FALSE(d.box.diagonal);
  RobustOptions to_the_end;
  to_the_end.box.diagonal_abandon_after = 0;
  to_the_end.box.diagonal_abandon_ratio = 1e300;
  RobustDetails d1;
  const Measurement m1 = MeasureRobust(InputFromPair(pair), to_the_end, &d1);
  ASSERT_EQ(m1.obstacles.size(), 1u) << m1.reason;
  EXPECT_FALSE(d1.box.diagonal_abandoned);
  EXPECT_FALSE(d1.box.diagonal);
  EXPECT_EQ(m1.obstacles[0].length, m.obstacles[0].length);
  EXPECT_EQ(m1.obstacles[0].width, m.obstacles[0].width);
  EXPECT_EQ(m1.obstacles[0].height, m.obstacles[0].height);
  EXPECT_EQ(*m1.obstacles[0].sigma_width, *m.obstacles[0].sigma_width);
}

// dim_light with read noise 4 DN and JPEG 80: SGBM keeps only part of the dark box, and
// the fit from the points' minimum-area rectangle is a local minimum 46 px RMS off the
// silhouette (width 1 mm, was -46.5 mm). The start turned 45 deg from that rectangle
// (diagonal_start_deg) finds the box. Without it, the restart from the silhouette's own
// box must recover it; without restarts too it must not (so the test shows the restart
// is what does it).
TEST(RobustBox, SilhouetteRestartRecoversPartialCluster) {
  render::Scene s = LoadRepoScene("dim_light", 4);
  s.sensor.read_sigma = 4.0;
  s.sensor.jpeg_quality = 80;
  const render::StereoPair pair = Render(s);
  {
    RobustDetails d;
    const Measurement m = MeasureRobust(InputFromPair(pair), RobustOptions{}, &d);
    EXPECT_TRUE(d.box.diagonal);
    EXPECT_LT(d.box.silhouette_rms_px, 4.0);
    ExpectBox(m, TruthOf(pair), 0.005, false);
  }
  RobustOptions restart_only;
  restart_only.box.diagonal_start_deg = 0;
  RobustDetails d;
  const Measurement m = MeasureRobust(InputFromPair(pair), restart_only, &d);
  EXPECT_FALSE(d.box.diagonal);
  EXPECT_TRUE(d.box.restarted);
  EXPECT_LT(d.box.silhouette_rms_px, 4.0);
  ExpectBox(m, TruthOf(pair), 0.005, false);

  RobustOptions no_restart = restart_only;
  no_restart.box.restart_silhouette_px = 0;
  RobustDetails d0;
  const Measurement m0 = MeasureRobust(InputFromPair(pair), no_restart, &d0);
  EXPECT_EQ(d0.box.restarts, 0);
  EXPECT_GT(d0.box.silhouette_rms_px, 10.0);
  // That fit leaves its outline unexplained: each extent's sigma carries the excess of the
  // outline's robust scale over its own noise, at the box's depth (outline_sigma); the
  // restart's next to none.
  const double excess =
      std::sqrt(std::pow(d0.box.silhouette_scale_px, 2) - std::pow(no_restart.box.silhouette_sigma_px, 2));
  EXPECT_NEAR(d0.box.sigma_outline, excess * d0.box.mean_depth / pair.calib.f(), 1e-9);
  EXPECT_GT(d0.box.sigma_outline, 0.01);
  ASSERT_EQ(m0.obstacles.size(), 1u) << m0.reason;
  EXPECT_GE(*m0.obstacles[0].sigma_width, d0.box.sigma_outline);
  EXPECT_LT(d.box.sigma_outline, 0.003);
  RobustOptions no_term = no_restart;
  no_term.box.outline_sigma = false;
  RobustDetails d1;
  MeasureRobust(InputFromPair(pair), no_term, &d1);
  EXPECT_EQ(d1.box.sigma_outline, 0.0);
  EXPECT_LT(d1.box.sigma_width, d0.box.sigma_width);
}

// The residual blocks' shared per-evaluation values (BoxFitOptions::share_per_evaluation)
// give the very numbers that computing them in every block gives: the same fit, to the
// bit, on an outline-only fit (paper_box) and on one placed by image edges (grey on grey).
TEST(RobustBox, SharedProjectionsGiveTheSameFit) {
  for (const char* scene : {"paper_box", "carpet_grey_on_grey"}) {
    const render::StereoPair pair = Render(LoadRepoScene(scene, 4));
    RobustOptions shared, unshared;
    unshared.box.share_per_evaluation = false;
    RobustDetails a, b;
    const Measurement ma = MeasureRobust(InputFromPair(pair), shared, &a);
    const Measurement mb = MeasureRobust(InputFromPair(pair), unshared, &b);
    ASSERT_TRUE(a.box.ok && b.box.ok) << scene << ": " << a.box.reason << " / " << b.box.reason;
    EXPECT_GT(a.box.silhouette_points, 100) << scene;
    if (std::string(scene) == "carpet_grey_on_grey") {
      EXPECT_GT(a.box.edge_targets, 0) << scene;
    }
    EXPECT_EQ(a.box.iterations, b.box.iterations) << scene;
    EXPECT_EQ(a.box.final_cost, b.box.final_cost) << scene;
    EXPECT_EQ(a.box.silhouette_rms_px, b.box.silhouette_rms_px) << scene;
    EXPECT_EQ(a.box.sigma_length, b.box.sigma_length) << scene;
    EXPECT_EQ(a.box.sigma_width, b.box.sigma_width) << scene;
    EXPECT_EQ(a.box.sigma_height, b.box.sigma_height) << scene;
    // Every output of the measurement, timings aside.
    nlohmann::json ja = ma.ToJson(), jb = mb.ToJson();
    for (nlohmann::json* j : {&ja, &jb}) {
      j->erase("total_ms");
      for (auto& [name, stage] : (*j)["stages"].items()) stage.erase("ms");
    }
    EXPECT_EQ(ja.at("obstacles").dump(), jb.at("obstacles").dump()) << scene;
    EXPECT_EQ(ja.at("stages").at("box_fit").dump(), jb.at("stages").at("box_fit").dump()) << scene;
  }
}

}  // namespace robust_box_test
}  // namespace
}  // namespace stepover::pipeline
