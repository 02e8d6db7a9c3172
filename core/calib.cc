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
// "%YAML:1.0\n---%YAML:1.0\n...", "%YAML:1.\1\0a ...", "---%:1\n--*-\n", "   dt: d\n  .0\n-",
// "---\n!, =:]\nP19-\nl"). Rejecting each such input as the fuzzer finds it does not end;
// instead calib.yml is held to the YAML that OpenCV's FileStorage writes and a calibration
// needs, checked line by line, and only that reaches OpenCV:
// - printable ASCII text (line ends allowed; anything in a comment); spaces, not tabs,
//   outside quotes;
// - an optional directive "%YAML:1.N" (or "%YAML 1.N") alone on the first line;
// - "---" alone on its line, once, before any key; "..." alone, after the last;
// - at the top a map of lines "key: value" or "key:" (a block follows, indented deeper);
//   nested blocks are maps of such lines or sequences of "- value" lines, and a line lines
//   up with the block it belongs to;
// - keys: a letter or '_', then letters, digits, '_', '-', '.';
// - values: an optional "!!tag" (as !!opencv-matrix, alone on its line when a block
//   follows), then a plain word or words (no [ ] { } , : # ! or quotes inside), a
//   quoted string closed on its line, or a [ ] / { } flow collection of such values
//   (keys in { }), which may go on over lines indented deeper than its key;
// - no '%', anchor or alias ('&', '*'), block scalar ('|', '>'), or reserved ('@', '`',
//   '?') characters.
// Returns the text with its comments removed.
class CalibYmlShape {
 public:
  explicit CalibYmlShape(const std::string& path) : path_(path) {}

  // One content line: its comment and trailing blanks removed, not blank, not ---/...;
  // `lead` is the index of its first non-blank character.
  void Line(const std::string& line, size_t lead, const std::string& where) {
    if (!flow_.empty()) {
      if (lead <= flow_indent_)
        Fail(where, "a [ ] or { } going on over lines indented deeper than its key, got " + std::to_string(lead) +
                        " spaces");
      Flow(line, lead, where);
      return;
    }
    if (pending_) {
      if (!blocks_.empty() && lead <= blocks_.back().indent)
        Fail(pending_where_, "a value, or a block indented deeper on the next line, after the ':' or tag");
      blocks_.push_back({lead, Kind::kUnknown});
      pending_ = false;
    } else if (blocks_.empty()) {
      blocks_.push_back({lead, Kind::kUnknown});
    } else {
      if (lead > blocks_.back().indent)
        Fail(where, "a line lined up with the one before (a value goes on its key's line, or a block after \"key:\"),"
                    " got " + std::to_string(lead) + " spaces");
      while (!blocks_.empty() && blocks_.back().indent > lead) blocks_.pop_back();
      if (blocks_.empty() || blocks_.back().indent != lead)
        Fail(where, "an indentation that lines up with an enclosing block (YAML), got " + std::to_string(lead) +
                        " spaces");
    }
    Block& b = blocks_.back();
    const size_t n = line.size();
    if (line[lead] == '-' && (lead + 1 == n || line[lead + 1] == ' ')) {
      if (blocks_.size() == 1) Fail(where, "a map of keys at the top (image_width: ..., K1: ...), not a \"- \" item");
      if (b.kind == Kind::kMap) Fail(where, "keys or \"- \" items in one block, not both");
      b.kind = Kind::kSeq;
      const size_t v = Skip(line, lead + 1);
      if (v == n) Fail(where, "a value after \"- \" (blocks inside an item are not read)");
      Value(line, v, where, true);
      return;
    }
    if (b.kind == Kind::kSeq) Fail(where, "keys or \"- \" items in one block, not both");
    b.kind = Kind::kMap;
    size_t k = lead;
    if (!IsKeyStart(line[k]))
      Fail(where, "a key (a letter or '_', then letters, digits, '_', '-' or '.') and ':', got \"" +
                      line.substr(lead) + "\"");
    while (k < n && IsKeyChar(line[k])) ++k;
    if (k == n || line[k] != ':')
      Fail(where, "':' right after the key \"" + line.substr(lead, k - lead) + "\", got \"" + line.substr(lead) + "\"");
    if (++k == n) {
      Open(where);
      return;
    }
    if (line[k] != ' ') Fail(where, "a space after the key's ':'");
    Value(line, Skip(line, k), where, false);
  }

  void End() {
    if (!flow_.empty()) throw InputError(path_, "", "every [ and { closed (the file ends inside one)");
    if (pending_) Fail(pending_where_, "a value, or a block indented deeper on the next line, after the ':' or tag");
  }

 private:
  enum class Kind { kUnknown, kMap, kSeq };
  struct Block {
    size_t indent;
    Kind kind;
  };
  // What an open [ ] or { } takes next.
  enum class Next { kFirst, kAfterComma, kComma, kColon, kValue };
  struct Collection {
    char close;
    Next next;
  };

  [[noreturn]] void Fail(const std::string& where, const std::string& expected) const {
    throw InputError(path_, where, expected);
  }
  static bool IsKeyStart(char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_'; }
  static bool IsKeyChar(char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
  }
  static size_t Skip(const std::string& s, size_t i) {
    while (i < s.size() && s[i] == ' ') ++i;
    return i;
  }
  // A block follows, indented deeper.
  void Open(const std::string& where) {
    pending_ = true;
    pending_where_ = where;
  }
  // The index just past the quoted string that starts at s[i].
  size_t QuotedEnd(const std::string& s, size_t i, const std::string& where) const {
    const char q = s[i];
    for (size_t j = i + 1; j < s.size(); ++j) {
      if (s[j] == q) return j + 1;
      if (q == '"' && s[j] == '\\') {
        if (j + 1 == s.size() || !std::strchr("\\\"nrt", s[j + 1]))
          Fail(where, "in a \"string\" only the escapes \\\\ \\\" \\n \\r \\t");
        ++j;
      }
    }
    Fail(where, std::string("the string's closing ") + q + " on its line");
  }
  // A block value: the line from s[i] on (i < s.size(), s[i] not blank).
  void Value(const std::string& s, size_t i, const std::string& where, bool item) {
    const size_t n = s.size();
    if (s.compare(i, 2, "!!") == 0) {
      size_t j = i + 2;
      while (j < n && IsKeyChar(s[j])) ++j;
      if (j == i + 2) Fail(where, "a tag's name after \"!!\" (as !!opencv-matrix)");
      if (j == n) {
        if (item) Fail(where, "a value after the tag (blocks inside an item are not read)");
        Open(where);
        return;
      }
      if (s[j] != ' ') Fail(where, "a space or the line's end after the tag \"" + s.substr(i, j - i) + "\"");
      i = Skip(s, j);
    }
    const char c = s[i];
    if (c == '[' || c == '{') {
      flow_indent_ = blocks_.back().indent;
      Flow(s, i, where);
      return;
    }
    if (c == '"' || c == '\'') {
      if (QuotedEnd(s, i, where) != n) Fail(where, "nothing after the string's closing quote");
      return;
    }
    if (c == '!') Fail(where, "a tag only as \"!!name\" (as !!opencv-matrix)");
    if (c == '-' && (i + 1 == n || s[i + 1] == ' ')) Fail(where, "a value, not a \"- \" item, on this line");
    for (size_t j = i; j < n; ++j)
      if (std::strchr("[]{},:#!\"'", s[j]))
        Fail(where, item && s[j] == ':' ? "a value as the item (\"- key: value\" maps inside a sequence are not read)"
                                        : std::string("a plain value without '") + s[j] +
                                              "' inside (quote it), got \"" + s.substr(i) + "\"");
  }
  // A value's place in the innermost open collection.
  void Item(const std::string& where) {
    if (flow_.empty()) return;
    Collection& o = flow_.back();
    if (o.close == ']' ? (o.next == Next::kFirst || o.next == Next::kAfterComma) : o.next == Next::kValue) {
      o.next = Next::kComma;
      return;
    }
    if (o.next == Next::kComma) Fail(where, "a ',' between the values of a [ ] or { }");
    Fail(where, "a plain key (a letter or '_', then letters, digits, '_', '-', '.') and ':' in { }");
  }
  // A flow collection's text from s[i] on; it may end on a later line.
  void Flow(const std::string& s, size_t i, const std::string& where) {
    const size_t n = s.size();
    while (i < n) {
      const char c = s[i];
      if (c == ' ') {
        ++i;
        continue;
      }
      if (flow_.empty() && c != '[' && c != '{') Fail(where, "nothing after the closing ] or }");
      if (c == '[' || c == '{') {
        Item(where);
        flow_.push_back({c == '[' ? ']' : '}', Next::kFirst});
        ++i;
      } else if (c == ']' || c == '}') {
        const Collection o = flow_.back();
        if (c != o.close) Fail(where, std::string("'") + o.close + "' to close the collection, got '" + c + "'");
        if (o.next == Next::kAfterComma) Fail(where, std::string("a value after ',' (none before '") + c + "')");
        if (o.next == Next::kColon || o.next == Next::kValue) Fail(where, "\"key: value\" pairs in { }");
        flow_.pop_back();
        ++i;
      } else if (c == ',') {
        if (flow_.back().next != Next::kComma) Fail(where, "a value before each ',' in a [ ] or { }");
        flow_.back().next = Next::kAfterComma;
        ++i;
      } else if (c == ':') {
        // (OpenCV writes its flow maps as "{ a:1, b:2 }".)
        if (flow_.back().next != Next::kColon) Fail(where, "':' only after a key in { }");
        flow_.back().next = Next::kValue;
        ++i;
      } else if (c == '"' || c == '\'') {
        Item(where);
        i = QuotedEnd(s, i, where);
      } else {
        size_t j = i;
        while (j < n && !std::strchr(" ,[]{}:", s[j])) {
          if (!IsKeyChar(s[j]) && s[j] != '+')
            Fail(where, std::string("numbers or plain words in a [ ] or { } (quote anything else), got '") + s[j] +
                            "'");
          ++j;
        }
        Collection& o = flow_.back();
        if (o.close == '}' && (o.next == Next::kFirst || o.next == Next::kAfterComma)) {
          if (!IsKeyStart(c))
            Fail(where, "a key in { } that starts with a letter or '_'");
          o.next = Next::kColon;
        } else {
          Item(where);
        }
        i = j;
      }
    }
  }

  const std::string& path_;
  std::vector<Block> blocks_;  // the enclosing blocks, innermost last
  bool pending_ = false;       // the last line ended in "key:" or a tag: a deeper block follows
  std::string pending_where_;
  std::vector<Collection> flow_;  // the [ ] and { } open, innermost last
  size_t flow_indent_ = 0;        // the indent of the line whose value they are
};

std::string CheckedCalibYmlText(const std::string& path, const std::string& text) {
  std::string out;
  out.reserve(text.size());
  bool seen_content = false, seen_start = false, seen_end = false;
  size_t line_no = 0;
  CalibYmlShape shape(path);
  for (size_t pos = 0; pos < text.size();) {
    const size_t eol = std::min(text.find('\n', pos), text.size());
    std::string line = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    const std::string where = "line " + std::to_string(line_no);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    // The comment: from a '#' outside quotes that starts the line or follows a blank.
    // Also the first tab outside quotes (one before the comment or among the trailing
    // blanks is allowed).
    char quote = 0;
    size_t cut = line.size(), tab = std::string::npos;
    for (size_t i = 0; i < line.size(); ++i) {
      const char ch = line[i];
      if (quote) {
        if (ch == quote) quote = 0;
      } else if (ch == '"' || ch == '\'') {
        quote = ch;
      } else if (ch == '#' && (i == 0 || line[i - 1] == ' ' || line[i - 1] == '\t')) {
        cut = i;
        break;
      } else if (ch == '\t' && tab == std::string::npos) {
        tab = i;
      }
    }
    line.resize(cut);
    while (!line.empty() && (line.back() == ' ' || line.back() == '\t')) line.pop_back();
    if (tab < line.size()) throw InputError(path, where, "spaces, not tabs, outside quoted strings");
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
    const size_t lead = line.find_first_not_of(' ');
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
      shape.Line(line, lead, where);
    }
    out += line + "\n";
  }
  shape.End();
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
