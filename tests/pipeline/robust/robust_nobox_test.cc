// No box: "obstacles": [] with a reason, never a NaN (issue 4); the same through
// `stepover measure DIR --method robust`. And the triangulation refinement stage on
// exact synthetic matches: linear (eqs. 9-12) = closed form, refinement changes nothing.
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "pipeline/paper/triangulation.h"
#include "tests/pipeline/robust_test_util.h"

namespace stepover::pipeline {
namespace {
namespace robust_nobox_test {

TEST(RobustNoBox, EmptyObstaclesWithReason) {
  const render::StereoPair pair = testing::Render(testing::LoadRepoScene("no_box", 2));
  const Measurement m = MeasureRobust(testing::InputFromPair(pair), RobustOptions{});
  EXPECT_TRUE(m.obstacles.empty());
  EXPECT_FALSE(m.reason.empty());
  const nlohmann::json j = m.ToJson();
  EXPECT_TRUE(j["obstacles"].is_array() && j["obstacles"].empty());
  EXPECT_EQ(j["method"], "robust");
  EXPECT_EQ(j.dump().find("NaN"), std::string::npos);

  // Through the CLI.
  const char* tmp = std::getenv("STEPOVER_TEST_TMP");
  const std::string dir = std::string(tmp ? tmp : "/tmp") + "/robust_nobox";
  render::WriteStereoPair(dir, pair);
  const std::string out = dir + "/m.json";
  std::filesystem::remove(out);
  std::filesystem::remove_all(dir + "/dbg");
  const std::string cmd =
      std::string(STEPOVER_BINARY) + " measure " + dir + " --method robust --quiet --out " + out + " --debug " + dir + "/dbg";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const nlohmann::json jf = nlohmann::json::parse(ReadFile(out));
  EXPECT_EQ(jf["method"], "robust");
  EXPECT_TRUE(jf["obstacles"].empty());
  EXPECT_FALSE(jf["reason"].get<std::string>().empty());
  // --debug writes the files both methods write, under the same names (pipeline/debug_output.h).
  for (const char* f : {"overlay_left.png", "disparity_color.png", "disparity.pfm", "cloud.ply"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/dbg/" + f)) << f;
}

TEST(RobustRefineTriangulation, ExactMatchesStayPut) {
  const StereoCalib calib = MakeParallelRig(640, 480, 600, 600, 319.5, 239.5, 0.06);
  RawPoints raw;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d X(-0.2 + 0.002 * i, -0.1 + 0.001 * i, 0.4 + 0.003 * i);
    const double u = 600 * X.x() / X.z() + 319.5, v = 600 * X.y() / X.z() + 239.5, d = 600 * 0.06 / X.z();
    raw.xyz.push_back(X);
    raw.uvd.emplace_back(float(u), float(v), float(d));
    raw.bgr.emplace_back(0, 0, 0);
  }
  // The float pixel coordinates round the matches: linear and closed form agree to them.
  for (size_t i = 0; i < raw.size(); ++i) {
    const cv::Vec3f& m = raw.uvd[i];
    const Eigen::Vector3d lin = TriangulateLinear(calib.P1, calib.P2, {m[0], m[1]}, {double(m[0]) - double(m[2]), m[1]});
    const double z = calib.DepthFromDisparity(m[2]);
    const Eigen::Vector3d closed((m[0] - 319.5) * z / 600, (m[1] - 239.5) * z / 600, z);
    EXPECT_LT((lin - closed).norm(), 1e-9);
    raw.xyz[i] = closed;
  }
  const RefineTriangulationResult r = RefineTriangulation(&raw, calib, RefineTriangulationOptions{});
  EXPECT_EQ(r.points, 200);
  EXPECT_LT(r.rms_linear_px, 1e-6);
  EXPECT_LE(r.rms_refined_px, r.rms_linear_px + 1e-9);
  EXPECT_LT(r.max_shift_mm, 1e-4);
  EXPECT_LT(r.linear_vs_closed_form_mm, 1e-6);
}

}  // namespace robust_nobox_test
}  // namespace
}  // namespace stepover::pipeline
