// Regressions of the readers' fuzzing (issue 14, fuzz/): each input once crashed, read
// out of bounds, hit undefined behaviour or broke a round trip, and is now an
// InputError naming the file and the key (or reads back). The inputs are also in the
// fuzz targets' corpora (fuzz/corpus/), replayed by ctest fuzz/ under the sanitizers.
#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/atomic_file.h"
#include "core/calib.h"
#include "core/error.h"
#include "eval/disparity_metrics.h"
#include "eval/metrics.h"
#include "eval/real_stereo.h"
#include "eval/sweep.h"

namespace stepover::eval {
namespace {
namespace readers_test {
namespace fs = std::filesystem;
using nlohmann::json;

std::string Tmp(const std::string& name) {
  const char* t = std::getenv("STEPOVER_TEST_TMP");
  const fs::path p = fs::path(t ? t : "/tmp") / "readers_test";
  fs::create_directories(p);
  return (p / name).string();
}

// The key of the InputError that `read` throws ("" when it throws none).
template <typename F>
std::string ErrorKey(F read) {
  try {
    read();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
    return e.key().empty() ? "(none)" : e.key();
  }
  return "";
}

TEST(CalibTxt, ValuesMustBeWholeFiniteNumbers) {
  const std::string good = "cam0=[1000 0 320; 0 1000 240; 0 0 1]\ncam1=[1000 0 330; 0 1000 240; 0 0 1]\n"
                           "doffs=10\nbaseline=175\nwidth=640\nheight=480\nndisp=80\n";
  WriteFileAtomic(Tmp("good.txt"), good);
  EXPECT_EQ(ReadMiddleburyCalibTxt(Tmp("good.txt")).ndisp, 80);
  auto key_of = [&](const std::string& from, const std::string& to) {
    std::string text = good;
    text.replace(text.find(from), from.size(), to);
    WriteFileAtomic(Tmp("bad.txt"), text);
    return ErrorKey([&] { ReadMiddleburyCalibTxt(Tmp("bad.txt")); });
  };
  EXPECT_EQ(key_of("width=640", "width=1e300"), "width");  // was cast to int: undefined
  EXPECT_EQ(key_of("height=480", "height=nan"), "height");
  EXPECT_EQ(key_of("ndisp=80", "ndisp=80.5"), "ndisp");
  EXPECT_EQ(key_of("baseline=175", "baseline=175mm"), "baseline");  // std::stod stopped at "mm"
  EXPECT_EQ(key_of("baseline=175", "baseline=nan"), "baseline");
}

// OpenCV's FileStorage never returned on a second %YAML directive (fuzz/calib_yml timeout).
// The key of the InputError that reading `text` as calib.yml (at `path`) gives.
std::string CalibYmlErrorKey(const std::string& path, const std::string& text) {
  WriteFileAtomic(path, text);
  return ErrorKey([&] { ReadCalibYml(path); });
}

TEST(CalibYml, SecondYamlDirectiveIsAnInputError) {
  const std::string p = Tmp("two_directives.yml");
  EXPECT_EQ(CalibYmlErrorKey(p, "%YAML:1.0\n---%YAML:1.0\n--*-\nimage_width: 16\nimage_height: 12\n"), "%YAML");
  EXPECT_EQ(CalibYmlErrorKey(p, "image_width: 16\n%YAML:1.0\n"), "%YAML");
  // A malformed directive.
  EXPECT_EQ(CalibYmlErrorKey(p, std::string("%YAML:1.\1\0a \0003 rows: 3\n", 20)), "%YAML");
  EXPECT_EQ(CalibYmlErrorKey(p, "%YAML:1.x\nimage_width: 16\n"), "%YAML");
  // The third timeout: no second directive, a '%' after the document start.
  EXPECT_EQ(CalibYmlErrorKey(p, "%YAML:1.0\n---%:1\n--*-\n"), "%YAML");
}

// calib.yml is held to the YAML a calibration needs (core/calib.cc CheckedCalibYmlText):
// each construct outside it is an InputError naming its line, before OpenCV reads the file.
TEST(CalibYml, OnlyTheYamlACalibrationNeedsReachesOpenCv) {
  const std::string p = Tmp("subset.yml");
  EXPECT_EQ(CalibYmlErrorKey(p, "%YAML:1.0\n--- x\nimage_width: 16\n"), "line 2");
  EXPECT_EQ(CalibYmlErrorKey(p, "%YAML:1.0\n---\nimage_width: 16\n---\n"), "line 4");
  EXPECT_EQ(CalibYmlErrorKey(p, "image_width: &a 16\nimage_height: *a\n"), "line 1");
  EXPECT_EQ(CalibYmlErrorKey(p, "image_width: 16\nimage_height: |\n  12\n"), "line 2");
  EXPECT_EQ(CalibYmlErrorKey(p, "image_width: 16\nimage_height: 1\x01" "2\n"), "line 2");
  EXPECT_EQ(CalibYmlErrorKey(p, "image_width: 16\n...\nimage_height: 12\n"), "line 3");
  // A line indented less than the one before that lines up with no enclosing block: OpenCV
  // 4.6's reader never returned on this one (fuzz/calib_yml timeout).
  EXPECT_EQ(CalibYmlErrorKey(p, "%YAML:1.0\n---\n\n   dt: d\n  .0\n-"), "line 5");
  EXPECT_EQ(CalibYmlErrorKey(p, "K1: !!opencv-matrix\n   rows: 3\n  cols: 3\n"), "line 3");
  // A key is a name and ':' (OpenCV's keys); a '[' in one is refused where it stands. A
  // collection in a value must close, on lines deeper than its key.
  EXPECT_EQ(CalibYmlErrorKey(p, "%YAML:1.0\n---\n\n   dtD2[: d\n  .0\n-"), "line 4");
  // Each line is a "key: value", a "key:" with a deeper block after it, or a "- value" in a
  // sequence: OpenCV 4.6's reader never returned on this file, whose lines are none of
  // those (fuzz/calib_yml timeout in CI).
  const std::pair<const char*, const char*> refused[] = {
      {"%YAML:1.0\n---\n!, =:]\nP19-\nl", "line 3"},
      {"image_width: 16\nP19-\n", "line 2"},
      {"image_width: 16\n   image_height: 12\n", "line 2"},  // deeper, no "key:" above
      {"image_width:\nimage_height: 12\n", "line 1"},        // "key:", no block after
      {"K1: !!opencv-matrix\n", "line 1"},
      {"a:\n   - 1\n   b: 2\n", "line 3"},  // items and keys in one block
      {"- 1\n", "line 1"},                    // the top is a map
      {"a: ! x\n", "line 1"},
      {"a: b: c\n", "line 1"},
      {"a: [ 1, , 2 ]\n", "line 1"},
      {"a: [ 1, 2 ] x\n", "line 1"},
      {"a: [ 1 }\n", "line 1"},
      {"a: { b 1 }\n", "line 1"},
      {"a: \"b\n", "line 1"},
      {"a:\t1\n", "line 1"},
  };
  for (const auto& [text, key] : refused) EXPECT_EQ(CalibYmlErrorKey(p, text), key) << text;
  EXPECT_EQ(CalibYmlErrorKey(p, "K1: !!opencv-matrix\n   data: [ 1,\n   2 ]\n"), "line 3");
  WriteFileAtomic(p, "K1: !!opencv-matrix\n   data: [ 1,\n      2,\n");
  try {
    ReadCalibYml(p);
    ADD_FAILURE() << "a file ending inside [ read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("every [ and { closed"), std::string::npos) << e.what();
  }
  // Layouts YAML allows pass the check (OpenCV then reads them, and the missing key is what
  // is refused): nested blocks closed to an outer one, a sequence under its key, a flow
  // collection going on over lines at any deeper indentation.
  EXPECT_EQ(CalibYmlErrorKey(p, "%YAML:1.0\n---\na:\n   b:\n      c: 1\n   d: 2\ne:\n   - 1\n   - 2\n"
                                "f: [ 1,\n        2,\n  3 ]\ng: 4\nh: \"x: \\\"y\\\"\"\ni: { j: [ 1, -2.5e+03 ], k: 'l' }\nio: { a:1, b:2 }\n"
                                "m: !!opencv-matrix\n   rows: 1\nn: plain words\n"),
            "image_width");
  // A real calibration with comments (any text there, '%' and UTF-8 too) and CRLF line
  // ends reads as the same calibration.
  const StereoCalib c = MakeParallelRig(640, 480, 600, 600, 319.5, 239.5, 0.06);
  const std::string clean = Tmp("clean.yml");
  WriteCalibYml(clean, c);
  std::string text = ReadFile(clean), commented;
  for (size_t pos = 0; pos < text.size();) {
    const size_t eol = text.find('\n', pos);
    std::string line = text.substr(pos, eol - pos);
    pos = eol + 1;
    if (line.rfind("K1:", 0) == 0) commented += "# 98% of the reprojection errors below 0.3 px, \xc2\xb5m-level\r\n";
    commented += line + (line.rfind("%YAML", 0) == 0 || line == "---" ? "" : "   # note") + "\r\n";
  }
  WriteFileAtomic(p, commented);
  const StereoCalib back = ReadCalibYml(p);
  EXPECT_DOUBLE_EQ(back.f(), 600);
  EXPECT_DOUBLE_EQ(back.baseline(), 0.06);
  EXPECT_EQ(back.image_width, 640);
}

// Every kind of value cv::FileStorage writes (numbers, infinities, strings with quotes and
// backslashes, vectors, empty and filled matrices, nested maps, sequences, flow maps and
// sequences, comments) passes the check: OpenCV reads the file, and the missing
// calibration key is what is refused.
TEST(CalibYml, WhatFileStorageWritesPassesTheCheck) {
  const std::string p = Tmp("filestorage.yml");
  {
    cv::FileStorage fs(p, cv::FileStorage::WRITE);
    fs << "n" << 3 << "x" << 1.5e-7 << "inf" << std::numeric_limits<double>::infinity() << "neg" << -2.5;
    fs << "s" << "hello world" << "q" << "he said \"hi\": ok" << "path" << "C:\\cam\\x";
    fs << "v" << std::vector<int>{1, 2, 3} << "e" << cv::Mat() << "m" << cv::Mat::eye(2, 3, CV_32F);
    fs << "map" << "{" << "a" << 1 << "b" << "two" << "}";
    fs << "seq" << "[" << 1 << 2 << "x y" << "]";
    fs << "flow_map" << "{:" << "a" << 1 << "b" << 2 << "}";
    fs << "flow_seq" << "[:" << 1 << 2 << "]";
    fs.writeComment("a comment: with # and %");
    fs << "t" << "Thu Dec 24 20:00:00 2026";
  }
  EXPECT_EQ(CalibYmlErrorKey(p, ReadFile(p)), "image_width") << ReadFile(p);
}

// WriteCalibTxt printed every number with six decimals: a focal length of 1e-7 px
// became 0.000000 and the file did not read back.
TEST(CalibTxt, WrittenFileReadsBack) {
  StereoCalib c = MakeParallelRig(640, 480, 1e-7, 1e-7, 319.5, 239.5, 0.06);
  WriteCalibTxt(Tmp("tiny_f.txt"), c, 64);
  const MiddleburyCalib back = ReadMiddleburyCalibTxt(Tmp("tiny_f.txt"));
  EXPECT_DOUBLE_EQ(back.calib.f(), 1e-7);
  // Ordinary values keep Middlebury's six decimals.
  c = MakeParallelRig(640, 480, 600, 600, 319.5, 239.5, 0.06);
  WriteCalibTxt(Tmp("normal.txt"), c, 64);
  EXPECT_EQ(ReadFile(Tmp("normal.txt")).rfind("cam0=[600.000000 0 319.500000; 0 600.000000 239.500000; 0 0 1]\n", 0), 0u);
}

TEST(GroundTruth, OnlyPngOrPnmAndHeadersOpenCvRefuses) {
  // A PGM header claiming 12147483 x 6047 px: OpenCV threw from inside imread (terminate).
  WriteFileAtomic(Tmp("huge.pgm"), std::string("P5\n12147483 6047\n255\n") + std::string(16, '\x7f'));
  EXPECT_EQ(ErrorKey([&] { LoadGroundTruthDisparity(Tmp("huge.pgm"), 8); }), "(none)");
  // A TIFF (or any format but PNG/PNM) behind a .png name is not decoded.
  WriteFileAtomic(Tmp("tiff.png"), std::string("II*\0\x08\0\0\0", 8) + std::string(64, '\0'));
  EXPECT_EQ(ErrorKey([&] { LoadGroundTruthDisparity(Tmp("tiff.png"), 256); }), "(none)");
  EXPECT_EQ(ErrorKey([&] { LoadEvalMask(Tmp("tiff.png")); }), "(none)");
}

TEST(RunsJson, OptionalKeysOfTheWrongTypeAreInputErrors) {
  const json run = json::parse(R"({"method": "paper", "detected": false, "true": [0.1, 0.05, 0.12],
                                   "measured": [null, null, null]})");
  EXPECT_EQ(RunsFromJson({{"runs", json::array({run})}}, "runs.json").runs.size(), 1u);
  auto key_of = [&](const char* k, const json& v) {
    json r = run;
    r[k] = v;
    return ErrorKey([&] { RunsFromJson({{"runs", json::array({r})}}, "runs.json"); });
  };
  EXPECT_EQ(key_of("index", 1e300), "runs[0].index");  // json::value<int> cast it: undefined
  EXPECT_EQ(key_of("index", -1), "runs[0].index");
  EXPECT_EQ(key_of("scene", 3), "runs[0].scene");  // json::value threw type_error
  EXPECT_EQ(key_of("crossable", "yes"), "runs[0].crossable");
  EXPECT_EQ(key_of("reason", json::array()), "runs[0].reason");
}

std::string SweepKey(const std::string& text) {
  WriteFileAtomic(Tmp("base.json"), R"({"name": "b", "boxes": [{"size": [0.1, 0.05, 0.12], "position": [0.45, 0]}]})");
  WriteFileAtomic(Tmp("sweep.json"), text);
  return ErrorKey([] { LoadSweep(Tmp("sweep.json")); });
}

TEST(SweepFile, SizesAndIndicesThatOverflow) {
  EXPECT_EQ(SweepKey(R"({"name": "s", "base": "base.json"})"), "");
  // Ten factors of 100 levels: the cell count (10^20) overflowed a long before the check.
  json grid = json::object();
  for (int f = 0; f < 10; ++f) {
    json levels = json::array();
    for (int v = 0; v < 100; ++v) levels.push_back(v);
    grid["lights.sun.azimuth_" + std::to_string(f)] = levels;
  }
  EXPECT_EQ(SweepKey(json{{"name", "s"}, {"base", "base.json"}, {"grid", grid}}.dump()), "grid");
  // An index of 11 digits (std::atoi: undefined; std::stoul past 20 digits: out_of_range).
  EXPECT_EQ(SweepKey(R"({"name": "s", "base": "base.json", "grid": {"boxes[99999999999].yaw": [1]}})"),
            "grid.boxes[99999999999].yaw");
  EXPECT_EQ(SweepKey(R"({"name": "s", "base": "base.json", "set": {"boxes[99999999999999999999999].yaw": 1}})"),
            "set.boxes[99999999999999999999999].yaw");
  // Integer bounds whose hi - lo + 1 does not fit a long.
  EXPECT_EQ(SweepKey(R"({"name": "s", "base": "base.json",
                         "random": {"count": 2, "ranges": {"seed": [-9223372036854775807, 9223372036854775807]}}})"),
            "random.ranges.seed");
  // A base that is not a regular file (a device would be read forever).
  EXPECT_EQ(SweepKey(R"({"name": "s", "base": "/dev/zero"})"), "base");
}

}  // namespace readers_test
}  // namespace
}  // namespace stepover::eval
