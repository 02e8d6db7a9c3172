#include "core/calib.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"

namespace stepover {

bool StereoCalib::IsRectified(double tol) const {
  auto is_eye = [&](const cv::Matx33d& m) { return cv::norm(m - cv::Matx33d::eye(), cv::NORM_INF) <= tol; };
  auto zero = [&](const cv::Mat& d) { return d.empty() || cv::norm(d, cv::NORM_INF) <= tol; };
  return is_eye(R1) && is_eye(R2) && zero(D1) && zero(D2);
}

StereoCalib MakeParallelRig(int width, int height, double fx, double fy, double cx, double cy, double baseline) {
  StereoCalib c;
  c.image_width = width;
  c.image_height = height;
  c.K1 = cv::Matx33d(fx, 0, cx, 0, fy, cy, 0, 0, 1);
  c.K2 = c.K1;
  c.R = cv::Matx33d::eye();
  c.T = cv::Vec3d(-baseline, 0, 0);
  c.R1 = c.R2 = cv::Matx33d::eye();
  c.P1 = cv::Matx34d(fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0);
  c.P2 = cv::Matx34d(fx, 0, cx, -fx * baseline, 0, fy, cy, 0, 0, 0, 1, 0);
  // As cv::stereoRectify: Q = [1 0 0 -cx; 0 1 0 -cy; 0 0 0 f; 0 0 -1/Tx (cx - cx')/Tx], Tx = -B.
  c.Q = cv::Matx44d(1, 0, 0, -cx, 0, 1, 0, -cy, 0, 0, 0, fx, 0, 0, 1.0 / baseline, 0);
  return c;
}

namespace {
std::string Num(double v) {
  std::ostringstream o;
  o.precision(6);
  o << v;
  return o.str();
}

std::string Shape(int rows, int cols) { return "a " + std::to_string(rows) + "x" + std::to_string(cols) + " matrix"; }

// An !!opencv-matrix node whose declared rows x cols is at most `max_elements`, checked
// before OpenCV reads it: it allocates what the header declares (a fuzzed calib.yml
// asked for 80 GB).
void CheckDeclaredSize(const cv::FileNode& n, const std::string& path, const char* key, long max_elements,
                       const std::string& want) {
  // FileNode::operator[] asserts (throws) on a node that is not a map.
  if (!n.isMap()) throw InputError(path, key, want + " (an !!opencv-matrix with rows, cols, dt, data)");
  const cv::FileNode rows = n["rows"], cols = n["cols"];
  if (!rows.isInt() || !cols.isInt())
    throw InputError(path, key, want + " (an !!opencv-matrix with rows, cols, dt, data)");
  const long r = static_cast<int>(rows), c = static_cast<int>(cols);
  if (r < 0 || c < 0 || r * c > max_elements)
    throw InputError(path, key, want + ", got " + std::to_string(r) + "x" + std::to_string(c));
}

// OpenCV's reading of a matrix node; its errors (and the standard library's it lets
// through, std::length_error) as InputError naming the key.
cv::Mat ReadNode(const cv::FileNode& n, const std::string& path, const char* key) {
  cv::Mat m;
  try {
    n >> m;
  } catch (const cv::Exception& e) {
    throw InputError(path, key, "a value OpenCV can read (" + e.msg + ")");
  } catch (const std::exception& e) {
    throw InputError(path, key, std::string("a value OpenCV can read (") + e.what() + ")");
  }
  return m;
}

// A matrix node: OpenCV's !!opencv-matrix of rows x cols finite numbers.
template <typename M>
M ReadMat(const cv::FileStorage& fs, const std::string& path, const char* key, int rows, int cols) {
  const cv::FileNode n = fs[key];
  if (n.empty()) throw InputError(path, key, Shape(rows, cols) + " (required)");
  CheckDeclaredSize(n, path, key, rows * cols, Shape(rows, cols));
  cv::Mat m = ReadNode(n, path, key);
  if (m.empty() || m.channels() != 1 || m.total() != static_cast<size_t>(rows * cols))
    throw InputError(path, key, Shape(rows, cols) + " of numbers");
  m.convertTo(m, CV_64F);
  if (!cv::checkRange(m)) throw InputError(path, key, Shape(rows, cols) + " of finite numbers (no .nan or .inf)");
  return M(m.reshape(1, rows));
}

cv::Mat ReadDist(const cv::FileStorage& fs, const std::string& path, const char* key) {
  const std::string want = "a distortion vector (1xN, N in 4,5,8,12,14)";
  const cv::FileNode n = fs[key];
  if (n.empty()) throw InputError(path, key, want + " (required)");
  CheckDeclaredSize(n, path, key, 14, want);
  cv::Mat m = ReadNode(n, path, key);
  const size_t k = m.total();
  if (m.channels() != 1 || !(k == 0 || k == 4 || k == 5 || k == 8 || k == 12 || k == 14))
    throw InputError(path, key, want);
  if (k == 0) return cv::Mat::zeros(1, 5, CV_64F);
  m.convertTo(m, CV_64F);
  if (!cv::checkRange(m)) throw InputError(path, key, want + " of finite numbers (no .nan or .inf)");
  return m.reshape(1, 1).clone();
}

int ReadInt(const cv::FileStorage& fs, const std::string& path, const char* key) {
  const cv::FileNode n = fs[key];
  if (n.empty() || !n.isInt() || static_cast<int>(n) <= 0) throw InputError(path, key, "a positive integer");
  return static_cast<int>(n);
}

// A camera matrix [fx 0 cx; 0 fy cy; 0 0 1] (or the left 3x3 of a projection matrix).
void CheckIntrinsics(const std::string& path, const char* key, double fx, double fy, const double* last_row) {
  if (!(fx > 0) || !(fy > 0))
    throw InputError(path, key, "positive focal lengths fx and fy, got " + Num(fx) + " and " + Num(fy));
  if (last_row[0] != 0 || last_row[1] != 0 || last_row[2] != 1)
    throw InputError(path, key, "a last row [0, 0, 1], got [" + Num(last_row[0]) + ", " + Num(last_row[1]) + ", " +
                                    Num(last_row[2]) + "]");
}

// A rotation: orthonormal with determinant +1 (to 1e-4: hand-written files round).
void CheckRotation(const std::string& path, const char* key, const cv::Matx33d& r) {
  const double off = cv::norm(r.t() * r - cv::Matx33d::eye(), cv::NORM_INF);
  if (!(off <= 1e-4) || !(cv::determinant(r) > 0))
    throw InputError(path, key, "a rotation matrix (orthonormal to 1e-4, determinant +1), got |R^T R - I| = " +
                                    Num(off) + ", det " + Num(cv::determinant(r)));
}

// Values no rig can have (issue 14: measure accepted camera_height -0.4 and .nan).
void CheckPossible(const std::string& path, const StereoCalib& c) {
  CheckIntrinsics(path, "K1", c.K1(0, 0), c.K1(1, 1), &c.K1(2, 0));
  CheckIntrinsics(path, "K2", c.K2(0, 0), c.K2(1, 1), &c.K2(2, 0));
  CheckRotation(path, "R", c.R);
  CheckRotation(path, "R1", c.R1);
  CheckRotation(path, "R2", c.R2);
  if (!(cv::norm(c.T) > 0)) throw InputError(path, "T", "a non-zero translation (the baseline, metres)");
  if (!(c.P1(0, 0) > 0) || !(c.P1(1, 1) > 0))
    throw InputError(path, "P1", "positive focal lengths P1(0,0) and P1(1,1), got " + Num(c.P1(0, 0)) + " and " +
                                     Num(c.P1(1, 1)));
  if (!(c.P2(0, 0) > 0) || !(c.P2(1, 1) > 0))
    throw InputError(path, "P2", "positive focal lengths P2(0,0) and P2(1,1), got " + Num(c.P2(0, 0)) + " and " +
                                     Num(c.P2(1, 1)));
  if (!(c.baseline() > 0))
    throw InputError(path, "P2", "P2(0,3) = -f * baseline with baseline > 0 (right camera on +x), got baseline " +
                                     Num(c.baseline()));
  if (c.camera_height && !(std::isfinite(*c.camera_height) && *c.camera_height > 0))
    throw InputError(path, "camera_height", "a positive height above the floor (metres), got " + Num(*c.camera_height));
  if (c.floor_plane) {
    const cv::Vec4d& p = *c.floor_plane;
    const double norm = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    if (!(std::abs(norm - 1) <= 1e-3))
      throw InputError(path, "floor_plane", "[nx, ny, nz, d] with a unit normal (|n| = 1 to 1e-3), got |n| = " + Num(norm));
    if (!(p[3] > 0))
      throw InputError(path, "floor_plane", "d > 0 (the camera above the floor, n pointing up), got d = " + Num(p[3]));
  }
}

// OpenCV 4.6's YAML reader never returns on some malformed input (found by fuzz/calib_yml:
// "%YAML:1.0\n---%YAML:1.0\n...", "%YAML:1.\1\0a ...", "---%:1\n--*-\n"). Rejecting
// each such input as the fuzzer finds it does not end; instead calib.yml is held to the part
// of YAML a calibration needs, and only that reaches OpenCV:
// - printable ASCII text (tabs and line ends allowed; anything in a comment);
// - an optional directive "%YAML:1.N" (or "%YAML 1.N") alone on the first line;
// - "---" alone on its line, once, before any key; "..." alone, after the last;
// - keys, numbers, strings, [ ] { } flow collections, "- " items and !!tags: no '%', anchor
//   or alias ('&', '*'), block scalar ('|', '>'), or reserved ('@', '`', '?') characters.
// Returns the text with its comments removed.
std::string CheckedCalibYmlText(const std::string& path, const std::string& text) {
  std::string out;
  out.reserve(text.size());
  bool seen_content = false, seen_start = false, seen_end = false;
  size_t line_no = 0;
  // The block indentation: the enclosing blocks' indents, innermost last; the depth of
  // [ ] and { } collections open at the end of the previous line.
  std::vector<size_t> indents;
  int flow_depth = 0;
  for (size_t pos = 0; pos < text.size();) {
    const size_t eol = std::min(text.find('\n', pos), text.size());
    std::string line = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    const std::string where = "line " + std::to_string(line_no);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    // The comment: from a '#' outside quotes that starts the line or follows a blank.
    char quote = 0;
    size_t cut = line.size();
    for (size_t i = 0; i < line.size(); ++i) {
      const char ch = line[i];
      if (quote) {
        if (ch == quote) quote = 0;
      } else if (ch == '"' || ch == '\'') {
        quote = ch;
      } else if (ch == '#' && (i == 0 || line[i - 1] == ' ' || line[i - 1] == '\t')) {
        cut = i;
        break;
      }
    }
    line.resize(cut);
    while (!line.empty() && (line.back() == ' ' || line.back() == '\t')) line.pop_back();
    if (line_no == 1 && line.rfind("%YAML", 0) == 0) {
      bool ok = line.size() > 8 && (line[5] == ':' || line[5] == ' ') && line.compare(6, 2, "1.") == 0;
      for (size_t k = 8; ok && k < line.size(); ++k) ok = std::isdigit(static_cast<unsigned char>(line[k]));
      if (!ok) throw InputError(path, "%YAML", "the directive \"%YAML:1.N\" alone on the first line, got \"" + line + "\"");
      out += line + "\n";
      continue;
    }
    for (const char ch : line) {
      const unsigned char u = static_cast<unsigned char>(ch);
      if (ch == '%')
        throw InputError(path, "%YAML",
                         "a '%' only in the \"%YAML:1.N\" directive on the first line (" + where + ")");
      if (u == '\t') continue;
      if (u < 0x20 || u >= 0x7f)
        throw InputError(path, where, cv::format("printable ASCII text (a byte 0x%02x outside a comment)", u));
      if (std::strchr("&*|>@`?", ch))
        throw InputError(path, where, std::string("keys, numbers and !!opencv-matrix values, without YAML's '") + ch +
                                          "' (anchors, aliases, block scalars are not read)");
    }
    const size_t lead = line.find_first_not_of(" \t");
    if (lead == std::string::npos) {
      out += "\n";
      continue;
    }
    if (line.compare(lead, 3, "---") == 0) {
      if (lead != 0 || line.size() != 3 || seen_start || seen_content)
        throw InputError(path, where, "\"---\" alone on its line, once, before the first key");
      seen_start = true;
    } else if (line.compare(lead, 3, "...") == 0) {
      if (lead != 0 || line.size() != 3 || seen_end)
        throw InputError(path, where, "\"...\" alone on its line, once, after the last key");
      seen_end = true;
    } else {
      if (seen_end) throw InputError(path, where, "nothing after the document's end \"...\"");
      seen_content = true;
      // Indentation, as YAML requires it: a line indented less than the one before lines
      // up with a block it closes; a [ ] or { } that goes on over lines does so deeper
      // than its key; the file does not end inside one. OpenCV 4.6's reader loops forever
      // on some lines that break the first rule ("   dt: d\n  .0\n-", found by
      // fuzz/calib_yml, and "   dtD2[: d\n  .0\n-", where the '[' is part of a key).
      if (flow_depth > 0) {
        // A collection going on over lines: deeper than the block that holds it (YAML).
        if (!indents.empty() && lead <= indents.back())
          throw InputError(path, where, "a [ ] or { } going on over lines indented deeper than its key, got " +
                                            std::to_string(lead) + " spaces");
      } else {
        if (indents.empty() || lead > indents.back()) {
          indents.push_back(lead);  // the first block, a nested one, or a plain value going on
        } else {
          while (!indents.empty() && indents.back() > lead) indents.pop_back();
          if (indents.empty() || indents.back() != lead)
            throw InputError(path, where, "an indentation that lines up with an enclosing block (YAML), got " +
                                              std::to_string(lead) + " spaces");
        }
      }
      // The [ ] and { } depth at the line's end (outside quotes). Outside a collection, a
      // bracket opens one only where a value starts (the line's content, after "- " or
      // after a key's ": "): in "a[: 1" it is part of the key, as YAML reads it.
      char q = 0, before = 0;  // the last non-blank character outside quotes
      for (size_t i = lead; i < line.size(); ++i) {
        const char ch = line[i];
        if (q) {
          if (ch == q) q = 0;
        } else if (ch == '"' || ch == '\'') {
          q = ch;
        } else if (ch == '[' || ch == '{') {
          if (flow_depth > 0 || i == lead || (before == ':' && line[i - 1] == ' ') ||
              (before == '-' && i >= 2 && line[i - 1] == ' ' && line.find_first_not_of(" \t-", lead) == i))
            ++flow_depth;
        } else if ((ch == ']' || ch == '}') && flow_depth > 0) {
          --flow_depth;
        }
        if (!q && ch != ' ' && ch != '\t') before = ch;
      }
    }
    out += line + "\n";
  }
  if (flow_depth > 0) throw InputError(path, "", "every [ and { closed (the file ends inside one)");
  return out;
}
}  // namespace

StereoCalib ReadCalibYml(const std::string& path) {
  if (!std::filesystem::exists(path)) throw InputError(path, "", "a calibration file (calib.yml)");
  const std::string text = CheckedCalibYmlText(path, ReadFile(path));
  cv::FileStorage fs;
  try {
    if (!fs.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML))
      throw InputError(path, "", "an OpenCV FileStorage YAML file");
  } catch (const InputError&) {
    throw;
  } catch (const cv::Exception& e) {
    throw InputError(path, "", "an OpenCV FileStorage YAML file (" + e.msg + ")");
  } catch (const std::exception& e) {
    throw InputError(path, "", std::string("an OpenCV FileStorage YAML file (") + e.what() + ")");
  }
  // FileStorage::operator[] asserts (throws) when the top level is not a map.
  if (!fs.root().isMap()) throw InputError(path, "", "a YAML map of calibration keys (image_width, K1, ...)");
  StereoCalib c;
  c.image_width = ReadInt(fs, path, "image_width");
  c.image_height = ReadInt(fs, path, "image_height");
  c.K1 = ReadMat<cv::Matx33d>(fs, path, "K1", 3, 3);
  c.K2 = ReadMat<cv::Matx33d>(fs, path, "K2", 3, 3);
  c.D1 = ReadDist(fs, path, "D1");
  c.D2 = ReadDist(fs, path, "D2");
  c.R = ReadMat<cv::Matx33d>(fs, path, "R", 3, 3);
  c.T = cv::Vec3d(ReadMat<cv::Matx31d>(fs, path, "T", 3, 1).val);
  c.R1 = ReadMat<cv::Matx33d>(fs, path, "R1", 3, 3);
  c.R2 = ReadMat<cv::Matx33d>(fs, path, "R2", 3, 3);
  c.P1 = ReadMat<cv::Matx34d>(fs, path, "P1", 3, 4);
  c.P2 = ReadMat<cv::Matx34d>(fs, path, "P2", 3, 4);
  c.Q = ReadMat<cv::Matx44d>(fs, path, "Q", 4, 4);
  if (!fs["camera_height"].empty()) {
    const cv::FileNode n = fs["camera_height"];
    if (!n.isReal() && !n.isInt()) throw InputError(path, "camera_height", "a number (metres)");
    c.camera_height = static_cast<double>(n);
  }
  if (!fs["floor_plane"].empty()) c.floor_plane = cv::Vec4d(ReadMat<cv::Matx14d>(fs, path, "floor_plane", 1, 4).val);
  // The belief's 1-sigma, where calib.yml states it.
  const std::pair<const char*, std::optional<double>*> sigmas[] = {
      {"camera_height_sigma", &c.camera_height_sigma}, {"pitch_sigma", &c.pitch_sigma}, {"roll_sigma", &c.roll_sigma},
      {"focal_sigma_rel", &c.focal_sigma_rel}, {"baseline_sigma_rel", &c.baseline_sigma_rel}};
  for (const auto& [key, field] : sigmas) {
    const cv::FileNode n = fs[key];
    if (n.empty()) continue;
    const double v = (n.isReal() || n.isInt()) ? static_cast<double>(n) : -1.0;
    if (!std::isfinite(v) || v < 0) throw InputError(path, key, "a non-negative number (the belief's 1-sigma)");
    *field = v;
  }
  CheckPossible(path, c);
  return c;
}

void WriteCalibYml(const std::string& path, const StereoCalib& c) {
  WriteFileAtomicVia(path, [&](const std::string& tmp) {
    // Encoded in memory, written by WriteFileAtomic: FileStorage does not report a failed
    // write to a file (a full disk left a truncated calib.yml).
    cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    if (!fs.isOpened()) throw std::runtime_error("cannot write " + tmp);
    fs << "image_width" << c.image_width << "image_height" << c.image_height;
    fs << "K1" << cv::Mat(c.K1) << "D1" << c.D1 << "K2" << cv::Mat(c.K2) << "D2" << c.D2;
    fs << "R" << cv::Mat(c.R) << "T" << cv::Mat(c.T);
    fs << "R1" << cv::Mat(c.R1) << "R2" << cv::Mat(c.R2) << "P1" << cv::Mat(c.P1) << "P2" << cv::Mat(c.P2);
    fs << "Q" << cv::Mat(c.Q);
    if (c.camera_height) fs << "camera_height" << *c.camera_height;
    if (c.floor_plane) fs << "floor_plane" << cv::Mat(cv::Matx14d(c.floor_plane->val));
    if (c.camera_height_sigma) fs << "camera_height_sigma" << *c.camera_height_sigma;
    if (c.pitch_sigma) fs << "pitch_sigma" << *c.pitch_sigma;
    if (c.roll_sigma) fs << "roll_sigma" << *c.roll_sigma;
    if (c.focal_sigma_rel) fs << "focal_sigma_rel" << *c.focal_sigma_rel;
    if (c.baseline_sigma_rel) fs << "baseline_sigma_rel" << *c.baseline_sigma_rel;
    WriteFileAtomic(tmp, fs.releaseAndGetString());
  });
}

void WriteCalibTxt(const std::string& path, const StereoCalib& c, int ndisp) {
  // Six decimals (Middlebury's style) where they keep seven significant digits; smaller
  // magnitudes in full, so that the file reads back (a focal length of 1e-7 px printed
  // as 0.000000 did not).
  auto num = [](double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, v == 0 || std::abs(v) >= 1 ? "%.6f" : "%.17g", v);
    return std::string(buf);
  };
  auto k = [&](const cv::Matx34d& P) {
    return "[" + num(P(0, 0)) + " 0 " + num(P(0, 2)) + "; 0 " + num(P(1, 1)) + " " + num(P(1, 2)) + "; 0 0 1]";
  };
  std::ostringstream o;
  o.precision(10);
  o << "cam0=" << k(c.P1) << "\n"
    << "cam1=" << k(c.P2) << "\n"
    << "doffs=" << c.doffs() << "\n"
    << "baseline=" << c.baseline() * 1000.0 << "\n"
    << "width=" << c.image_width << "\n"
    << "height=" << c.image_height << "\n"
    << "ndisp=" << ndisp << "\n";
  WriteFileAtomic(path, o.str());
}

}  // namespace stepover
