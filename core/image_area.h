#pragma once
// An area of an image that a caller may leave as "all of it".
#include <opencv2/core.hpp>

namespace stepover {

// The area that stands for the whole image (any negative width does).
inline const cv::Rect kWholeImage(0, 0, -1, -1);

// `area` within an image of `size`: all of it where area's width is negative, else
// their intersection.
inline cv::Rect AreaIn(const cv::Rect& area, cv::Size size) {
  const cv::Rect image(0, 0, size.width, size.height);
  return area.width < 0 ? image : area & image;
}

}  // namespace stepover
