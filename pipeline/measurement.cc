#include "pipeline/measurement.h"

#include "core/atomic_file.h"

namespace stepover::pipeline {

const StageReport* Measurement::Stage(const std::string& name) const {
  for (const auto& s : stages)
    if (s.name == name) return &s;
  return nullptr;
}

nlohmann::json Measurement::ToJson() const {
  nlohmann::json j;
  j["method"] = method;
  j["obstacles"] = nlohmann::json::array();
  for (const auto& o : obstacles) {
    nlohmann::json jo = {{"length", o.length}, {"width", o.width}, {"height", o.height},
                         {"distance", o.distance}, {"extent_along_walk", o.extent_along_walk}};
    if (o.sigma_length) jo["sigma_length"] = *o.sigma_length;
    if (o.sigma_width) jo["sigma_width"] = *o.sigma_width;
    if (o.sigma_height) jo["sigma_height"] = *o.sigma_height;
    nlohmann::json fp = nlohmann::json::array();
    for (const auto& c : o.footprint_floor) fp.push_back({c.x(), c.y(), c.z()});
    jo["footprint_floor"] = fp;
    jo["decision"] = {{"crossable", o.decision.crossable},
                      {"step_height", o.decision.step_height},
                      {"step_length", o.decision.step_length}};
    j["obstacles"].push_back(jo);
  }
  j["reason"] = reason;
  nlohmann::json st = nlohmann::json::object();
  for (const auto& s : stages) {
    nlohmann::json f = s.figures.is_object() ? s.figures : nlohmann::json::object();
    f["ms"] = s.ms;
    st[s.name] = f;
  }
  j["stages"] = st;
  j["total_ms"] = total_ms;
  return j;
}

void WriteMeasurement(const std::string& path, const Measurement& m) {
  WriteFileAtomic(path, m.ToJson().dump(2) + "\n");
}

}  // namespace stepover::pipeline
