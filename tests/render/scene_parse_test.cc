// Scene files: defaults, strictness, and bad input that must exit 2 naming the key.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/robot.h"
#include "render/scene.h"
#include "tests/run_stepover.h"

namespace stepover::render {
namespace {
namespace scene_parse_test {
namespace fs = std::filesystem;
using nlohmann::json;

std::string TmpDir() {
  const char* t = std::getenv("STEPOVER_TEST_TMP");
  fs::path p = fs::path(t ? t : "/tmp") / "scene_parse";
  fs::create_directories(p);
  return p.string();
}

json Minimal() {
  return json::parse(R"({"name": "t", "boxes": [{"size": [0.1, 0.05, 0.12], "position": [0.45, 0.0]}]})");
}

std::string ErrorOf(const json& j) {
  try {
    ParseScene(j, "bad.json", TmpDir());
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(SceneParse, DefaultsFilled) {
  const Scene s = ParseScene(Minimal(), "t.json", ".");
  EXPECT_EQ(s.camera.width, 640);
  EXPECT_EQ(s.camera.height, 480);
  EXPECT_DOUBLE_EQ(s.camera.cx, 319.5);
  EXPECT_DOUBLE_EQ(s.camera.baseline, 0.06);
  EXPECT_DOUBLE_EQ(s.camera.pitch, 30.0);
  EXPECT_EQ(s.render.spp, 4);
  EXPECT_EQ(s.sensor.gamma, "srgb");
  ASSERT_EQ(s.boxes.size(), 1u);
  EXPECT_DOUBLE_EQ(s.boxes[0].height, 0.12);
  EXPECT_DOUBLE_EQ(s.robot.max_step_height, 0.15);
}

TEST(SceneParse, RoundTripThroughJson) {
  const Scene s = ParseScene(Minimal(), "t.json", ".");
  const json j = SceneToJson(s);
  const Scene t = ParseScene(j, "t.json", ".");
  EXPECT_EQ(SceneToJson(t), j);
}

TEST(SceneParse, ContractExampleParses) {
  const json j = json::parse(R"({
    "name": "paper_box", "seed": 7,
    "camera": {"width": 640, "height": 480, "fx": 600.0, "fy": 600.0, "cx": 319.5, "cy": 239.5,
               "baseline": 0.06, "position": [0.0, 0.0, 0.40], "yaw": 0.0, "pitch": 30.0, "roll": 0.0},
    "floor": {"size": [6.0, 6.0], "material": {"texture": {"type": "tiles", "scale": 0.3}, "color": [0.55, 0.5, 0.45]}},
    "boxes": [{"size": [0.0985, 0.0475, 0.1198], "position": [0.45, 0.0], "yaw": 15.0,
               "material": {"color": [0.8, 0.1, 0.1], "texture": {"type": "noise", "scale": 0.01, "contrast": 0.3}}}],
    "lights": {"sun": {"azimuth": 135.0, "elevation": 50.0, "irradiance": 3.0, "color": [1.0, 0.97, 0.92], "angular_diameter": 0.5},
               "ambient": {"radiance": 0.25, "color": [0.9, 0.95, 1.0]}},
    "sensor": {"exposure": 1.0, "bit_depth": 8, "noise": {"read_sigma": 1.0, "full_well": 6000},
               "blur_sigma": 0.0, "gamma": "srgb", "jpeg_quality": 0, "right_gain": 1.0},
    "render": {"spp": 4},
    "robot": {"max_step_height": 0.15, "max_step_length": 0.30, "foot_length": 0.12, "clearance": 0.02}})");
  const Scene s = ParseScene(j, "paper_box.json", ".");
  EXPECT_EQ(s.seed, 7u);
  EXPECT_EQ(s.floor.material.texture.type, Texture::Type::kTiles);
  EXPECT_DOUBLE_EQ(s.floor.material.texture.scale, 0.3);
  EXPECT_DOUBLE_EQ(s.boxes[0].yaw, 15.0);
  EXPECT_DOUBLE_EQ(s.sensor.full_well, 6000.0);
}

struct BadCase {
  const char* what;
  const char* patch;  // JSON merge-patch onto Minimal(), or a full override
  const char* key;    // the key path the message must name
};

class BadScene : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadScene, NamesFileAndKey) {
  json j = Minimal();
  j.merge_patch(json::parse(GetParam().patch));
  const std::string msg = ErrorOf(j);
  ASSERT_FALSE(msg.empty()) << GetParam().what << ": parsed without error";
  EXPECT_NE(msg.find("bad.json"), std::string::npos) << msg;
  EXPECT_NE(msg.find(GetParam().key), std::string::npos) << msg;
  EXPECT_NE(msg.find("expected"), std::string::npos) << msg;
  EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
}

const BadCase kBadCases[] = {
    {"unknown top key", R"({"camra": {}})", "camra"},
    {"misspelt nested key", R"({"lights": {"sun": {"elevaton": 10}}})", "lights.sun.elevaton"},
    {"wrong type", R"({"camera": {"fx": "600"}})", "camera.fx"},
    {"negative box size", R"({"boxes": [{"size": [0.1, -0.05, 0.1], "position": [0.45, 0]}]})", "boxes[0].size[1]"},
    {"floating box", R"({"boxes": [{"size": [0.1, 0.05, 0.1], "position": [0.45, 0, 0.2]}]})", "boxes[0].position[2]"},
    {"intersecting boxes",
     R"({"boxes": [{"size": [0.1, 0.05, 0.1], "position": [0.45, 0]}, {"size": [0.1, 0.05, 0.1], "position": [0.48, 0.01]}]})",
     "boxes[1]"},
    {"camera below floor", R"({"camera": {"position": [0, 0, -0.1]}})", "camera.position[2]"},
    {"missing image texture", R"({"floor": {"material": {"texture": {"type": "image", "path": "nope.png"}}}})",
     "floor.material.texture.path"},
    {"unknown texture type", R"({"floor": {"material": {"texture": {"type": "marble"}}}})", "floor.material.texture.type"},
    {"bad gamma", R"({"sensor": {"gamma": "rec709"}})", "sensor.gamma"},
    {"colour outside [0,1]", R"({"boxes": [{"size": [0.1, 0.05, 0.1], "position": [0.45, 0], "material": {"color": [1.5, 0, 0]}}]})",
     "boxes[0].material.color[0]"},
    {"misspelt box key", R"({"boxes": [{"size": [0.1, 0.05, 0.1], "position": [0.45, 0], "colour": [1, 0, 0]}]})",
     "boxes[0].colour"},
    {"spp zero", R"({"render": {"spp": 0}})", "render.spp"},
    {"jpeg with 16 bit", R"({"sensor": {"bit_depth": 16, "jpeg_quality": 80}})", "sensor.jpeg_quality"},
};
INSTANTIATE_TEST_SUITE_P(All, BadScene, ::testing::ValuesIn(kBadCases));

TEST(SceneParse, ImageTextureThatIsNotAnImage) {
  const std::string dir = TmpDir();
  std::ofstream(dir + "/not_an_image.png") << "this is text, not a PNG";
  json j = Minimal();
  j["floor"] = {{"material", {{"texture", {{"type", "image"}, {"path", "not_an_image.png"}}}}}};
  const std::string msg = ErrorOf(j);
  EXPECT_NE(msg.find("floor.material.texture.path"), std::string::npos) << msg;
  EXPECT_NE(msg.find("OpenCV can read"), std::string::npos) << msg;
}

TEST(SceneParse, ImageTextureLoadsRelativeToSceneFile) {
  const std::string dir = TmpDir();
  cv::Mat img(8, 8, CV_8UC3, cv::Scalar(255, 128, 0));
  ASSERT_TRUE(cv::imwrite(dir + "/tex.png", img));
  json j = Minimal();
  j["floor"] = {{"material", {{"texture", {{"type", "image"}, {"path", "tex.png"}, {"scale", 0.5}}}}}};
  const Scene s = ParseScene(j, "t.json", dir);
  const cv::Mat& t = s.floor.material.texture.image;
  ASSERT_EQ(t.type(), CV_32FC3);
  // The file holds BGR (255, 128, 0); the texture is linear RGB.
  EXPECT_NEAR(t.at<cv::Vec3f>(0, 0)[0], 0.0f, 1e-6);
  EXPECT_NEAR(t.at<cv::Vec3f>(0, 0)[1], 0.2158605f, 1e-4);  // sRGB 128 -> linear
  EXPECT_NEAR(t.at<cv::Vec3f>(0, 0)[2], 1.0f, 1e-6);
}

// A scene's robot block is read by the parser of robot.json and `measure --robot`
// (core/robot.h): the same blocks accepted, the same errors.
TEST(SceneParse, RobotBlockAsMeasureReadsIt) {
  for (const char* robot : {R"({"clearance": 0.03})", R"({"clearence": 0.02})", R"({"foot_length": -1})",
                            R"({"max_step_height": "0.2"})", R"({"max_step_length": 10.5})", R"([1, 2])"}) {
    const json scene = {{"robot", json::parse(robot)}};
    std::string from_scene, from_file;
    try {
      ParseScene(scene, "s.json", TmpDir());
    } catch (const InputError& e) {
      from_scene = e.what();
    }
    try {
      ParseRobotFile(scene, "s.json");
    } catch (const InputError& e) {
      from_file = e.what();
    }
    EXPECT_EQ(from_scene, from_file) << robot;
  }
  EXPECT_DOUBLE_EQ(ParseScene({{"robot", {{"clearance", 0.03}}}}, "s.json", TmpDir()).robot.clearance, 0.03);
}

// The command line: each malformed scene file exits 2 with a one-line message naming the key.
TEST(SceneParse, CliExitsTwoNamingTheKey) {
  const std::string dir = TmpDir();
  int n = 0;
  for (const BadCase& c : kBadCases) {
    json j = Minimal();
    j.merge_patch(json::parse(c.patch));
    const std::string path = dir + "/bad_" + std::to_string(n++) + ".json";
    std::ofstream(path) << j.dump(2);
    int rc = -1;
    const std::string out =
        test_util::RunStepover("render " + path + " --out " + dir + "/out", &rc, test_util::Stderr::kCapture);
    EXPECT_EQ(rc, 2) << c.what << ": " << out;
    EXPECT_NE(out.find(c.key), std::string::npos) << c.what << ": " << out;
    EXPECT_NE(out.find(path), std::string::npos) << c.what << ": " << out;
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << c.what << ": " << out;
  }
  EXPECT_FALSE(fs::exists(dir + "/out/truth.json"));
}

}  // namespace scene_parse_test
}  // namespace
}  // namespace stepover::render
