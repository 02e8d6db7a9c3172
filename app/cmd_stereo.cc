// stepover stereo LEFT RIGHT --calib FILE --method sgbm|grow --out disp.pfm
// Dense disparity over a full frame with the project's matchers (eval/real_stereo.h),
// written as Middlebury PFM (float32, inf = no match). An unrectified pair (calib.yml
// with distortion or R1/R2 != I) is rectified first; the disparity is then in the
// rectified left frame. The range comes from --ndisp, else calib.txt's ndisp, else
// width / 4.
#include <cstdio>
#include <string>

#include <opencv2/imgproc.hpp>

#include "app/command.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/rectify.h"
#include "core/threads.h"
#include "eval/real_stereo.h"

namespace stepover::app {
namespace {

cv::Mat To8Bit(const cv::Mat& img, const std::string& path) {
  cv::Mat out = img;
  if (out.channels() == 4) cv::cvtColor(out, out, cv::COLOR_BGRA2BGR);
  if (out.channels() != 1 && out.channels() != 3) throw InputError(path, "", "a grey or colour image");
  if (out.depth() == CV_16U) out.convertTo(out, CV_8U, 1.0 / 257.0);
  if (out.depth() != CV_8U) throw InputError(path, "", "an 8- or 16-bit image");
  return out;
}

CommandRegistrar reg("stereo", "Dense disparity of a stereo pair over the full frame; writes Middlebury PFM",
                     [](CLI::App& sub) -> Runner {
  struct Args {
    std::string left, right, calib, method = "grow", out = "disp.pfm";
    int ndisp = 0, block = 5, threads = 0;
  };
  auto a = std::make_shared<Args>();
  sub.add_option("LEFT", a->left, "Left image (rectified, or described by a calib.yml to rectify it)")->required();
  sub.add_option("RIGHT", a->right, "Right image")->required();
  sub.add_option("--calib", a->calib, "calib.yml (contract; rectified first if needed) or Middlebury calib.txt")
      ->required();
  sub.add_option("--method", a->method,
                 "grow: the paper's SIFT-seeded region growing; sgbm: the robust method's SGBM (3way, LR check); "
                 "opencv-sgbm: plain cv::StereoSGBM 3WAY; opencv-sgbm-wls: SGBM + ximgproc WLS filter; "
                 "opencv-qds: contrib QuasiDenseStereo")
      ->capture_default_str();
  sub.add_option("--ndisp", a->ndisp, "Disparity range [0, ndisp) (0: calib.txt's ndisp, else width/4)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  sub.add_option("--block", a->block, "SGBM block size (odd)")->capture_default_str();
  sub.add_option("--out", a->out, "Output disparity, Middlebury PFM (inf = no match)")->capture_default_str();
  AddThreadsOption(sub, a->threads);
  return [a]() {
    ThreadLimit limit(a->threads);
    const eval::MiddleburyCalib mc = eval::ReadAnyCalib(a->calib);
    cv::Mat left = ReadImage(a->left), right = ReadImage(a->right);
    if (left.size() != right.size() || left.type() != right.type())
      throw InputError(a->right, "", "the size and pixel type of " + a->left);
    if (mc.calib.image_width != left.cols || mc.calib.image_height != left.rows)
      throw InputError(a->calib, "width/height", "the images' size " + std::to_string(left.cols) + "x" +
                                                     std::to_string(left.rows));
    if (!mc.calib.IsRectified()) {
      const RectifiedPair r = Rectify(left, right, mc.calib);
      left = r.left;
      right = r.right;
    }
    eval::StereoMatcherOptions o;
    o.method = a->method;
    o.block_size = a->block;
    o.ndisp = a->ndisp > 0 ? a->ndisp : mc.ndisp > 0 ? std::min(mc.ndisp, left.cols) : std::max(16, left.cols / 4);
    const eval::StereoMatcherResult r =
        eval::RunStereoMatcher(To8Bit(left, a->left), To8Bit(right, a->right), o);
    WritePfm(a->out, r.disparity);
    const int valid = cv::countNonZero(r.disparity < std::numeric_limits<float>::infinity());
    std::fprintf(stderr, "stereo: %s, ndisp %d: %d of %d pixels matched (%.1f %%) in %.1f ms; wrote %s\n",
                 o.method.c_str(), o.ndisp, valid, static_cast<int>(r.disparity.total()),
                 100.0 * valid / r.disparity.total(), r.ms, a->out.c_str());
    return 0;
  };
});

}  // namespace
}  // namespace stepover::app
