// A census-cost SGBM (OpenCV contrib's cv::stereo::StereoBinarySGBM) against cv::StereoSGBM
// as the robust method configures it, both raw (no left-right check, no refinement), on one
// rendered pair: how many of the true box's pixels and of the floor the right camera sees
// each covers, and how many it gets within 1 px of the true disparity. Issue 12 item 3
// names "a census cost" as a candidate; this is the record of that check, not built.
//
//   g++ -O2 -std=c++17 census_sgbm_study.cc -o census_sgbm_study $(pkg-config --cflags --libs opencv4)
//   for p in DATASET/*/; do
//     nd=$(grep -o '"ndisp": *[0-9]*' $p/truth.json | grep -o '[0-9]*$'); echo "$p $(( (nd + 15) / 16 * 16 ))"
//   done | xargs -P 2 -n 2 ./census_sgbm_study > study.txt
//   census_sgbm_study.py study.txt EVAL_DIR/runs.csv
//
// (truth.json's ndisp only sizes the search, as the robust method's own range does.)
// Prints per matcher: PAIR NAME box_px box_covered box_within_1px floor_px floor_covered
// floor_within_1px ms.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <opencv2/opencv.hpp>
#include <opencv2/stereo.hpp>

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: census_sgbm_study PAIR_DIR NUM_DISPARITIES\n");
    return 2;
  }
  const std::string d = argv[1];
  const int ndisp = std::atoi(argv[2]);
  const cv::Mat L = cv::imread(d + "/left.png", cv::IMREAD_GRAYSCALE), R = cv::imread(d + "/right.png", cv::IMREAD_GRAYSCALE);
  const cv::Mat gt = cv::imread(d + "/disp0.pfm", cv::IMREAD_UNCHANGED);
  const cv::Mat mask = cv::imread(d + "/mask_left.png", cv::IMREAD_UNCHANGED);  // 16-bit ids: 0 floor, 65535 nothing
  const cv::Mat occ = cv::imread(d + "/occlusion_left.png", cv::IMREAD_GRAYSCALE);
  if (L.empty() || R.empty() || gt.empty() || mask.empty() || occ.empty()) {
    std::fprintf(stderr, "%s: not a stepover pair\n", d.c_str());
    return 2;
  }
  auto score = [&](const char* name, const cv::Mat& d16, double ms) {
    long c[6] = {0, 0, 0, 0, 0, 0};
    for (int y = 0; y < L.rows; ++y)
      for (int x = 0; x < L.cols; ++x) {
        const float g = gt.at<float>(y, x);
        const int id = mask.at<unsigned short>(y, x);
        if (!std::isfinite(g) || occ.at<uchar>(y, x) || id == 65535) continue;
        const short s = d16.at<short>(y, x);
        const int o = id > 0 ? 0 : 3;
        ++c[o];
        if (s >= 0) {
          ++c[o + 1];
          if (std::abs(s / 16.0f - g) <= 1) ++c[o + 2];
        }
      }
    std::printf("%s %s %ld %ld %ld %ld %ld %ld %.0f\n", d.c_str(), name, c[0], c[1], c[2], c[3], c[4], c[5], ms);
  };
  using Clock = std::chrono::steady_clock;
  auto ms_since = [](Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); };
  {  // pipeline/stereo/sgbm_disparity.cc's matcher: block 5, P1 8 and P2 32 x 25, MODE_SGBM
    const auto t = Clock::now();
    cv::Mat d16;
    cv::StereoSGBM::create(0, ndisp, 5, 8 * 25, 32 * 25, -1, 31, 10, 100, 2, cv::StereoSGBM::MODE_SGBM)->compute(L, R, d16);
    score("sgbm", d16, ms_since(t));
  }
  {  // sparse census over 9 x 9 (the dense census stops at 5 x 5), contrib's default P1 / P2
    const auto t = Clock::now();
    auto s = cv::stereo::StereoBinarySGBM::create(0, ndisp, 9, 100, 1000, -1, 0, 10, 100, 2,
                                                  cv::stereo::StereoBinarySGBM::MODE_SGBM);
    s->setBinaryKernelType(cv::stereo::CV_SPARSE_CENSUS);
    s->setSubPixelInterpolationMethod(cv::stereo::CV_SIMETRICV_INTERPOLATION);
    cv::Mat d16;
    s->compute(L, R, d16);
    score("census9", d16, ms_since(t));
  }
  return 0;
}
