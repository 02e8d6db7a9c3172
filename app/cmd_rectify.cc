// stepover rectify DIR --out DIR2: rectifies the stereo pair in DIR (left.png,
// right.png, calib.yml with distortion and R1/R2/P1/P2 from `stepover calibrate`)
// and writes the rectified pair with its rectified calib.yml (K = P's 3x3, D = 0,
// R = R1 = R2 = I) and Middlebury calib.txt to DIR2. Bit depth and channels are kept.
#include <cstdio>
#include <filesystem>
#include <string>

#include "app/command.h"
#include "core/atomic_file.h"
#include "core/calib.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/rectify.h"
#include "core/threads.h"

namespace stepover::app {
namespace {

CommandRegistrar reg("rectify", "Rectify a calibrated stereo pair (undistort + rotate); writes the rectified pair",
                     [](CLI::App& sub) -> Runner {
  struct Args {
    std::string dir, out, left = "left.png", right = "right.png", calib;
    int ndisp = 128, threads = 0;
  };
  auto a = std::make_shared<Args>();
  sub.add_option("DIR", a->dir, "Folder with the unrectified pair and its calib.yml")->required();
  sub.add_option("--out", a->out, "Output folder (created): left.png, right.png, calib.yml, calib.txt")->required();
  sub.add_option("--left", a->left, "Left image's file name inside DIR")->capture_default_str();
  sub.add_option("--right", a->right, "Right image's file name inside DIR")->capture_default_str();
  sub.add_option("--calib", a->calib, "Calibration file (default DIR/calib.yml)");
  sub.add_option("--ndisp", a->ndisp, "ndisp written to calib.txt (Middlebury's disparity range)")
      ->capture_default_str()->check(CLI::PositiveNumber);
  AddThreadsOption(sub, a->threads);
  return [a]() {
    namespace fs = std::filesystem;
    ThreadLimit limit(a->threads);
    if (!fs::is_directory(a->dir)) throw InputError(a->dir, "", "a folder with a stereo pair and calib.yml");
    const std::string lp = (fs::path(a->dir) / a->left).string(), rp = (fs::path(a->dir) / a->right).string();
    const std::string cp = a->calib.empty() ? (fs::path(a->dir) / "calib.yml").string() : a->calib;
    const cv::Mat left = ReadImage(lp), right = ReadImage(rp);
    if (left.size() != right.size() || left.type() != right.type())
      throw InputError(rp, "", "the size and pixel type of " + lp);
    const StereoCalib calib = ReadCalibYml(cp);
    if (calib.image_width != left.cols || calib.image_height != left.rows)
      throw InputError(cp, "image_width/image_height",
                       "the images' size " + std::to_string(left.cols) + "x" + std::to_string(left.rows));
    const RectifiedPair r = Rectify(left, right, calib);
    MakeDirs(a->out);
    WriteImageAtomic((fs::path(a->out) / "left.png").string(), r.left);
    WriteImageAtomic((fs::path(a->out) / "right.png").string(), r.right);
    WriteCalibYml((fs::path(a->out) / "calib.yml").string(), r.calib);
    WriteCalibTxt((fs::path(a->out) / "calib.txt").string(), r.calib, a->ndisp);
    std::fprintf(stderr, "rectify: f %.3f px, baseline %.5f m, doffs %.3f px; wrote %s\n", r.calib.f(),
                 r.calib.baseline(), r.calib.doffs(), a->out.c_str());
    return 0;
  };
});

}  // namespace
}  // namespace stepover::app
