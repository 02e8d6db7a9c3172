#include "render/scene.h"

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <set>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>  // the IMREAD_* flags only: the codecs are core/image_io.h
#include <opencv2/imgproc.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/json.h"
#include "core/robot.h"

namespace stepover::render {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const char* TypeName(const json& j) {
  switch (j.type()) {
    case json::value_t::null: return "null";
    case json::value_t::boolean: return "a boolean";
    case json::value_t::string: return "a string";
    case json::value_t::array: return "an array";
    case json::value_t::object: return "an object";
    default: return "a number";
  }
}

// Strict reader of one JSON object: every key must be read, unknown keys are errors.
class ObjectReader {
 public:
  ObjectReader(const json& j, std::string file, std::string path) : j_(j), file_(std::move(file)), path_(std::move(path)) {
    if (!j_.is_object()) Fail(path_, std::string("an object, got ") + TypeName(j_));
  }
  ~ObjectReader() noexcept(false) {
    if (std::uncaught_exceptions() > 0) return;
    for (auto it = j_.begin(); it != j_.end(); ++it)
      if (!seen_.count(it.key())) Fail(Key(it.key()), "no such key (unknown keys are errors; check the spelling)");
  }
  [[noreturn]] void Fail(const std::string& key, const std::string& expected) const {
    throw InputError(file_, key.empty() ? std::string("(top level)") : key, expected);
  }
  std::string Key(const std::string& k) const { return path_.empty() ? k : path_ + "." + k; }
  const std::string& file() const { return file_; }
  bool Has(const std::string& k) const { return j_.contains(k); }
  const json* Get(const std::string& k) {
    seen_.insert(k);
    auto it = j_.find(k);
    return it == j_.end() ? nullptr : &*it;
  }

  // Number in [lo, hi] (inclusive unless open flags), default when absent.
  double Number(const std::string& k, double def, double lo, double hi, bool lo_open = false) {
    const json* v = Get(k);
    if (!v) return def;
    return CheckNumber(*v, Key(k), lo, hi, lo_open);
  }
  double RequiredNumber(const std::string& k, double lo, double hi, bool lo_open = false) {
    const json* v = Get(k);
    if (!v) Fail(Key(k), "a number (required)");
    return CheckNumber(*v, Key(k), lo, hi, lo_open);
  }
  int Integer(const std::string& k, int def, int lo, int hi) {
    const json* v = Get(k);
    if (!v) return def;
    if (!v->is_number_integer() && !(v->is_number_float() && std::floor(v->get<double>()) == v->get<double>()))
      Fail(Key(k), std::string("an integer in [") + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + Dump(*v));
    const double d = v->get<double>();
    if (d < lo || d > hi)
      Fail(Key(k), "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + Dump(*v));
    return static_cast<int>(d);
  }
  std::string String(const std::string& k, const std::string& def) {
    const json* v = Get(k);
    if (!v) return def;
    if (!v->is_string()) Fail(Key(k), std::string("a string, got ") + TypeName(*v));
    return v->get<std::string>();
  }
  std::vector<double> Vector(const std::string& k, size_t n, double lo, double hi, bool required,
                             const std::vector<double>& def) {
    const json* v = Get(k);
    if (!v) {
      if (required) Fail(Key(k), "an array of " + std::to_string(n) + " numbers (required)");
      return def;
    }
    if (!v->is_array() || v->size() != n)
      Fail(Key(k), "an array of " + std::to_string(n) + " numbers, got " + Dump(*v));
    std::vector<double> out;
    for (size_t i = 0; i < n; ++i) out.push_back(CheckNumber((*v)[i], Key(k) + "[" + std::to_string(i) + "]", lo, hi, false));
    return out;
  }

  static std::string Dump(const json& v) {
    std::string s = v.dump();
    return s.size() > 40 ? s.substr(0, 37) + "..." : s;
  }

 private:
  double CheckNumber(const json& v, const std::string& key, double lo, double hi, bool lo_open) const {
    auto range = [&] {
      auto f = [](double x) {
        if (x == HUGE_VAL) return std::string("inf");
        if (x == -HUGE_VAL) return std::string("-inf");
        std::ostringstream o;
        o << x;
        return o.str();
      };
      return std::string(lo_open ? "(" : "[") + f(lo) + ", " + f(hi) + "]";
    };
    if (!v.is_number()) Fail(key, "a number in " + range() + ", got " + TypeName(v));
    const double d = v.get<double>();
    if (!std::isfinite(d) || d < lo || d > hi || (lo_open && d == lo)) Fail(key, "a number in " + range() + ", got " + Dump(v));
    return d;
  }

  const json& j_;
  std::string file_, path_;
  std::set<std::string> seen_;
};

cv::Vec3d Color(ObjectReader& r, const std::string& k, const cv::Vec3d& def) {
  auto v = r.Vector(k, 3, 0.0, HUGE_VAL, false, {def[0], def[1], def[2]});
  return {v[0], v[1], v[2]};
}

Texture ParseTexture(const json& j, const std::string& file, const std::string& path, const std::string& base_dir) {
  Texture t;
  ObjectReader r(j, file, path);
  const std::string type = r.String("type", "none");
  static const std::map<std::string, Texture::Type> kTypes = {
      {"none", Texture::Type::kNone},   {"checker", Texture::Type::kChecker}, {"noise", Texture::Type::kNoise},
      {"tiles", Texture::Type::kTiles}, {"wood", Texture::Type::kWood},       {"image", Texture::Type::kImage}};
  auto it = kTypes.find(type);
  if (it == kTypes.end()) r.Fail(r.Key("type"), "one of none, checker, noise, tiles, wood, image; got \"" + type + "\"");
  t.type = it->second;
  t.scale = r.Number("scale", 0.1, 0.0, 1e3, true);
  t.contrast = r.Number("contrast", 0.5, 0.0, 1.0);
  t.rotation = r.Number("rotation", 0.0, -360.0, 360.0);
  if (t.type == Texture::Type::kImage) {
    t.path = r.String("path", "");
    if (t.path.empty()) r.Fail(r.Key("path"), "the image file's path (required for an image texture)");
    fs::path p(t.path);
    if (p.is_relative()) p = fs::path(base_dir) / p;
    t.resolved_path = p.lexically_normal().string();
    std::error_code ec;
    if (!fs::is_regular_file(t.resolved_path, ec))
      r.Fail(r.Key("path"), "an existing image file; \"" + t.resolved_path + "\" does not exist");
    cv::Mat img = TryReadImage(t.resolved_path, cv::IMREAD_COLOR);
    if (img.empty()) r.Fail(r.Key("path"), "an image OpenCV can read (PNG, JPEG, ...); \"" + t.resolved_path + "\" is not one");
    cv::cvtColor(img, img, cv::COLOR_BGR2RGB);  // Texture::image is RGB, OpenCV reads BGR
    // sRGB 8-bit to linear float.
    cv::Mat f;
    img.convertTo(f, CV_32FC3, 1.0 / 255.0);
    f.forEach<cv::Vec3f>([](cv::Vec3f& px, const int*) {
      for (int c = 0; c < 3; ++c) {
        const float v = px[c];
        px[c] = v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
      }
    });
    t.image = f;
  } else if (r.Has("path")) {
    r.Get("path");
    r.Fail(r.Key("path"), "no path unless texture.type is \"image\"");
  }
  return t;
}

Material ParseMaterial(const json& j, const std::string& file, const std::string& path, const std::string& base_dir,
                       const cv::Vec3d& default_color) {
  Material m;
  ObjectReader r(j, file, path);
  m.color = Color(r, "color", default_color);
  for (int c = 0; c < 3; ++c)
    if (m.color[c] > 1.0) r.Fail(r.Key("color") + "[" + std::to_string(c) + "]", "a linear albedo in [0, 1]");
  if (const json* t = r.Get("texture")) m.texture = ParseTexture(*t, file, r.Key("texture"), base_dir);
  return m;
}

}  // namespace

Scene ParseScene(const json& j, const std::string& file, const std::string& base_dir) {
  Scene s;
  s.source_file = file;
  ObjectReader top(j, file, "");
  s.name = top.String("name", "scene");
  if (s.name.empty() || s.name.find('/') != std::string::npos)
    top.Fail("name", "a non-empty name without '/' (it names output folders)");
  top.String("description", "");  // free text documenting the scene
  {
    const json* v = top.Get("seed");
    if (v) {
      if (!v->is_number_integer() || (v->is_number_integer() && !v->is_number_unsigned() && v->get<int64_t>() < 0))
        top.Fail("seed", "a non-negative integer, got " + ObjectReader::Dump(*v));
      s.seed = v->get<uint64_t>();
    }
  }

  if (const json* v = top.Get("camera")) {
    ObjectReader r(*v, file, "camera");
    CameraSpec& c = s.camera;
    c.width = r.Integer("width", c.width, 8, 16384);
    c.height = r.Integer("height", c.height, 8, 16384);
    c.fx = r.Number("fx", c.fx, 0.0, 1e6, true);
    c.fy = r.Number("fy", c.fx, 0.0, 1e6, true);
    c.cx = r.Number("cx", (c.width - 1) / 2.0, -1e6, 1e6);
    c.cy = r.Number("cy", (c.height - 1) / 2.0, -1e6, 1e6);
    c.baseline = r.Number("baseline", c.baseline, 0.0, 100.0, true);
    auto p = r.Vector("position", 3, -1e4, 1e4, false, {c.position.x(), c.position.y(), c.position.z()});
    c.position = Eigen::Vector3d(p[0], p[1], p[2]);
    if (c.position.z() <= 0) r.Fail("camera.position[2]", "a camera above the floor (z > 0), got " + std::to_string(c.position.z()));
    c.yaw = r.Number("yaw", c.yaw, -360.0, 360.0);
    c.pitch = r.Number("pitch", c.pitch, -89.0, 89.0);
    c.roll = r.Number("roll", c.roll, -180.0, 180.0);
  }

  if (const json* v = top.Get("floor")) {
    ObjectReader r(*v, file, "floor");
    auto sz = r.Vector("size", 2, 0.0, 1e4, false, {s.floor.size_x, s.floor.size_y});
    if (sz[0] <= 0 || sz[1] <= 0) r.Fail("floor.size", "two positive sizes in metres");
    s.floor.size_x = sz[0], s.floor.size_y = sz[1];
    auto ctr = r.Vector("center", 2, -1e4, 1e4, false, {0.0, 0.0});
    s.floor.center = Eigen::Vector2d(ctr[0], ctr[1]);
    if (const json* m = r.Get("material")) s.floor.material = ParseMaterial(*m, file, "floor.material", base_dir, {0.5, 0.5, 0.5});
  }

  if (const json* v = top.Get("boxes")) {
    if (!v->is_array()) top.Fail("boxes", std::string("an array of boxes, got ") + TypeName(*v));
    for (size_t i = 0; i < v->size(); ++i) {
      const std::string path = "boxes[" + std::to_string(i) + "]";
      ObjectReader r((*v)[i], file, path);
      BoxSpec b;
      auto sz = r.Vector("size", 3, -HUGE_VAL, HUGE_VAL, true, {});
      for (int k = 0; k < 3; ++k)
        if (!(sz[k] > 0 && sz[k] <= 100))
          r.Fail(path + ".size[" + std::to_string(k) + "]", "a positive size in metres (<= 100), got " + std::to_string(sz[k]));
      b.length = sz[0], b.width = sz[1], b.height = sz[2];
      const json* pos = r.Get("position");
      if (!pos) r.Fail(path + ".position", "the footprint centre [X, Y] on the floor (required)");
      if (!pos->is_array() || (pos->size() != 2 && pos->size() != 3) ||
          !std::all_of(pos->begin(), pos->end(), [](const json& e) { return e.is_number(); }))
        r.Fail(path + ".position", "[X, Y] (the footprint centre on the floor), got " + ObjectReader::Dump(*pos));
      b.position = Eigen::Vector2d((*pos)[0].get<double>(), (*pos)[1].get<double>());
      if (!b.position.allFinite()) r.Fail(path + ".position", "finite numbers");
      if (pos->size() == 3 && (*pos)[2].get<double>() != 0.0)
        r.Fail(path + ".position[2]", "0: a box stands on the floor (it would float or sink), got " +
                                          ObjectReader::Dump((*pos)[2]));
      b.yaw = r.Number("yaw", 0.0, -360.0, 360.0);
      if (const json* m = r.Get("material")) b.material = ParseMaterial(*m, file, path + ".material", base_dir, {0.8, 0.1, 0.1});
      else b.material.color = {0.8, 0.1, 0.1};
      s.boxes.push_back(b);
    }
    // Boxes stand on the floor side by side: no two footprints may overlap.
    for (size_t a = 0; a < s.boxes.size(); ++a)
      for (size_t b = a + 1; b < s.boxes.size(); ++b)
        if (FootprintsOverlap(s.boxes[a].AsBox(), s.boxes[b].AsBox()))
          top.Fail("boxes[" + std::to_string(b) + "]", "a box that does not intersect boxes[" + std::to_string(a) + "]");
    // The camera must not be inside a box.
    for (size_t a = 0; a < s.boxes.size(); ++a) {
      const Box bx = s.boxes[a].AsBox();
      const double c = std::cos(Deg2Rad(bx.yaw_deg)), sn = std::sin(Deg2Rad(bx.yaw_deg));
      const Eigen::Vector3d d = s.camera.position - Eigen::Vector3d(bx.cx, bx.cy, 0);
      const double lx = c * d.x() + sn * d.y(), ly = -sn * d.x() + c * d.y();
      if (std::abs(lx) <= bx.size_x / 2 && std::abs(ly) <= bx.size_y / 2 && d.z() <= bx.size_z)
        top.Fail("camera.position", "a camera outside boxes[" + std::to_string(a) + "]");
    }
  }

  if (const json* v = top.Get("lights")) {
    ObjectReader r(*v, file, "lights");
    if (const json* sun = r.Get("sun")) {
      if (sun->is_null()) {
        s.has_sun = false;
      } else {
        ObjectReader q(*sun, file, "lights.sun");
        s.sun.azimuth = q.Number("azimuth", s.sun.azimuth, -360.0, 360.0);
        s.sun.elevation = q.Number("elevation", s.sun.elevation, 0.0, 90.0, true);
        s.sun.irradiance = q.Number("irradiance", s.sun.irradiance, 0.0, 1e6);
        s.sun.color = Color(q, "color", s.sun.color);
        s.sun.angular_diameter = q.Number("angular_diameter", s.sun.angular_diameter, 0.0, 30.0);
      }
    }
    if (const json* amb = r.Get("ambient")) {
      ObjectReader q(*amb, file, "lights.ambient");
      s.ambient.radiance = q.Number("radiance", s.ambient.radiance, 0.0, 1e6);
      s.ambient.color = Color(q, "color", s.ambient.color);
    }
  }

  if (const json* v = top.Get("sensor")) {
    ObjectReader r(*v, file, "sensor");
    SensorSpec& t = s.sensor;
    t.exposure = r.Number("exposure", t.exposure, 0.0, 1e6, true);
    t.bit_depth = r.Integer("bit_depth", t.bit_depth, 8, 16);
    if (const json* n = r.Get("noise")) {
      ObjectReader q(*n, file, "sensor.noise");
      t.read_sigma = q.Number("read_sigma", t.read_sigma, 0.0, 1e5);
      t.full_well = q.Number("full_well", t.full_well, 0.0, 1e9);
    }
    t.blur_sigma = r.Number("blur_sigma", t.blur_sigma, 0.0, 50.0);
    t.gamma = r.String("gamma", t.gamma);
    if (t.gamma != "srgb" && t.gamma != "linear") r.Fail("sensor.gamma", "\"srgb\" or \"linear\", got \"" + t.gamma + "\"");
    t.jpeg_quality = r.Integer("jpeg_quality", t.jpeg_quality, 0, 100);
    if (t.jpeg_quality > 0 && t.bit_depth > 8) r.Fail("sensor.jpeg_quality", "0 when bit_depth > 8 (JPEG is 8-bit)");
    t.right_gain = r.Number("right_gain", t.right_gain, 0.0, 100.0, true);
  }

  if (const json* v = top.Get("render")) {
    ObjectReader r(*v, file, "render");
    s.render.spp = r.Integer("spp", s.render.spp, 1, 1024);
    s.render.shadow_rays = r.Integer("shadow_rays", s.render.shadow_rays, 1, 256);
    s.render.tile = r.Integer("tile", s.render.tile, 4, 256);
  }

  // The robot block as `measure --robot` and robot.json are read (core/robot.h).
  if (const json* v = top.Get("robot")) s.robot = ParseRobot(*v, file, "robot");

  if (const json* v = top.Get("prior")) {
    ObjectReader r(*v, file, "prior");
    PriorSpec& p = s.prior;
    p.camera_height_sigma = r.Number("camera_height_sigma", p.camera_height_sigma, 0.0, 1.0);
    p.pitch_sigma = r.Number("pitch_sigma", p.pitch_sigma, 0.0, 20.0);
    p.roll_sigma = r.Number("roll_sigma", p.roll_sigma, 0.0, 20.0);
    p.focal_sigma_rel = r.Number("focal_sigma_rel", p.focal_sigma_rel, 0.0, 0.2);
    p.baseline_sigma_rel = r.Number("baseline_sigma_rel", p.baseline_sigma_rel, 0.0, 0.2);
    s.has_prior = true;
  }
  return s;
}

Scene LoadScene(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(path, "", "an existing scene file (JSON)");
  const std::string text = ReadFile(path);
  const json j = ParseJsonText(text, path);
  std::string base = fs::path(path).parent_path().string();
  if (base.empty()) base = ".";
  return ParseScene(j, path, base);
}

namespace {
json Vec(const cv::Vec3d& v) { return {v[0], v[1], v[2]}; }
json TextureJson(const Texture& t) {
  static const char* kNames[] = {"none", "checker", "noise", "tiles", "wood", "image"};
  json j = {{"type", kNames[static_cast<int>(t.type)]}, {"scale", t.scale}, {"contrast", t.contrast},
            {"rotation", t.rotation}};
  if (t.type == Texture::Type::kImage) j["path"] = t.path;
  return j;
}
json MaterialJson(const Material& m) { return {{"color", Vec(m.color)}, {"texture", TextureJson(m.texture)}}; }
}  // namespace

json SceneToJson(const Scene& s) {
  json j;
  j["name"] = s.name;
  j["seed"] = s.seed;
  const CameraSpec& c = s.camera;
  j["camera"] = {{"width", c.width}, {"height", c.height}, {"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx}, {"cy", c.cy},
                 {"baseline", c.baseline}, {"position", {c.position.x(), c.position.y(), c.position.z()}},
                 {"yaw", c.yaw}, {"pitch", c.pitch}, {"roll", c.roll}};
  j["floor"] = {{"size", {s.floor.size_x, s.floor.size_y}}, {"center", {s.floor.center.x(), s.floor.center.y()}},
                {"material", MaterialJson(s.floor.material)}};
  j["boxes"] = json::array();
  for (const auto& b : s.boxes)
    j["boxes"].push_back({{"size", {b.length, b.width, b.height}}, {"position", {b.position.x(), b.position.y()}},
                          {"yaw", b.yaw}, {"material", MaterialJson(b.material)}});
  j["lights"]["sun"] = s.has_sun ? json{{"azimuth", s.sun.azimuth}, {"elevation", s.sun.elevation},
                                        {"irradiance", s.sun.irradiance}, {"color", Vec(s.sun.color)},
                                        {"angular_diameter", s.sun.angular_diameter}}
                                 : json(nullptr);
  j["lights"]["ambient"] = {{"radiance", s.ambient.radiance}, {"color", Vec(s.ambient.color)}};
  const SensorSpec& t = s.sensor;
  j["sensor"] = {{"exposure", t.exposure}, {"bit_depth", t.bit_depth},
                 {"noise", {{"read_sigma", t.read_sigma}, {"full_well", t.full_well}}},
                 {"blur_sigma", t.blur_sigma}, {"gamma", t.gamma}, {"jpeg_quality", t.jpeg_quality},
                 {"right_gain", t.right_gain}};
  j["render"] = {{"spp", s.render.spp}, {"shadow_rays", s.render.shadow_rays}, {"tile", s.render.tile}};
  j["robot"] = RobotToJson(s.robot);
  if (s.has_prior)
    j["prior"] = {{"camera_height_sigma", s.prior.camera_height_sigma}, {"pitch_sigma", s.prior.pitch_sigma},
                  {"roll_sigma", s.prior.roll_sigma}, {"focal_sigma_rel", s.prior.focal_sigma_rel},
                  {"baseline_sigma_rel", s.prior.baseline_sigma_rel}};
  return j;
}

}  // namespace stepover::render
