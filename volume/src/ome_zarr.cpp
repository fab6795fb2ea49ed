// OME-Zarr "multiscales" (NGFF 0.4 section "multiscales", 0.5 the same under attributes.ome):
// axes (name, type, unit), datasets (path, coordinateTransformations: scale then optional
// translation), and an optional multiscale-level coordinateTransformations applied after them.

#include "ome_zarr.hpp"

#include <nlohmann/json.hpp>

#include "unfurl/core/error.hpp"

namespace unfurl::volume::zarr {
namespace {

using nlohmann::json;

[[noreturn]] void fail(const std::string& where, const std::string& what) {
  throw InvalidInputError(where + ": OME multiscales: " + what);
}

std::vector<double> numbers(const json& j, const char* name, const std::string& where) {
  if (!j.is_array()) fail(where, std::string("'") + name + "' must be a list of numbers");
  std::vector<double> v;
  for (const json& x : j) {
    if (!x.is_number()) fail(where, std::string("'") + name + "' must hold numbers, got " + x.dump());
    v.push_back(x.get<double>());
  }
  return v;
}

// "coordinateTransformations": a scale, then optionally a translation (0.4 "identity" allowed).
void transforms(const json& list, std::vector<double>& scale, std::vector<double>& translation,
                const std::string& where) {
  if (!list.is_array()) fail(where, "'coordinateTransformations' must be a list");
  for (const json& t : list) {
    if (!t.is_object() || !t.contains("type") || !t["type"].is_string()) {
      fail(where, "a coordinate transformation needs a 'type'");
    }
    const std::string type = t["type"].get<std::string>();
    if (type == "scale") {
      if (!t.contains("scale")) fail(where, "a scale transformation given by 'path' is not supported");
      scale = numbers(t["scale"], "scale", where);
    } else if (type == "translation") {
      if (!t.contains("translation")) fail(where, "a translation given by 'path' is not supported");
      translation = numbers(t["translation"], "translation", where);
    } else if (type != "identity") {
      fail(where, "unsupported coordinate transformation '" + type + "'");
    }
  }
}

}  // namespace

std::optional<OmeMultiscale> parseOmeMultiscales(const std::string& attributes, const std::string& where) {
  json root;
  try {
    root = json::parse(attributes);
  } catch (const json::exception& e) {  // parse errors, and number overflow (out_of_range 406)
    throw InvalidInputError(where + ": invalid JSON (" + e.what() + ")");
  }
  if (!root.is_object() || !root.contains("multiscales")) return std::nullopt;
  const json& list = root["multiscales"];
  if (!list.is_array() || list.empty() || !list[0].is_object()) fail(where, "'multiscales' must be a non-empty list");
  const json& ms = list[0];
  OmeMultiscale out;
  if (ms.contains("version") && ms["version"].is_string()) out.version = ms["version"].get<std::string>();
  if (root.contains("version") && root["version"].is_string()) out.version = root["version"].get<std::string>();
  if (ms.contains("axes")) {
    if (!ms["axes"].is_array()) fail(where, "'axes' must be a list");
    for (const json& a : ms["axes"]) {
      OmeAxis axis;
      if (a.is_string()) {  // 0.3: names only
        axis.name = a.get<std::string>();
      } else if (a.is_object() && a.contains("name") && a["name"].is_string()) {
        axis.name = a["name"].get<std::string>();
        if (a.contains("type") && a["type"].is_string()) axis.type = a["type"].get<std::string>();
        if (a.contains("unit") && a["unit"].is_string()) axis.unit = a["unit"].get<std::string>();
      } else {
        fail(where, "an axis needs a 'name', got " + a.dump());
      }
      out.axes.push_back(axis);
    }
  }
  if (!ms.contains("datasets") || !ms["datasets"].is_array() || ms["datasets"].empty()) {
    fail(where, "'datasets' must be a non-empty list");
  }
  std::vector<double> msScale, msTranslation;
  if (ms.contains("coordinateTransformations"))
    transforms(ms["coordinateTransformations"], msScale, msTranslation, where);
  for (const json& d : ms["datasets"]) {
    if (!d.is_object() || !d.contains("path") || !d["path"].is_string()) fail(where, "a dataset needs a 'path'");
    OmeDataset ds;
    ds.path = d["path"].get<std::string>();
    if (d.contains("coordinateTransformations"))
      transforms(d["coordinateTransformations"], ds.scale, ds.translation, where);
    const std::size_t n = std::max({ds.scale.size(), ds.translation.size(), msScale.size(), msTranslation.size()});
    for (const auto* v : {&ds.scale, &ds.translation, &msScale, &msTranslation}) {
      if (!v->empty() && v->size() != n) fail(where, "dataset '" + ds.path + "': transformations of different lengths");
    }
    if (!out.axes.empty() && n != 0 && n != out.axes.size()) {
      fail(where, "dataset '" + ds.path + "': " + std::to_string(n) + " scale entries for " +
                      std::to_string(out.axes.size()) + " axes");
    }
    if (n > 0) {
      // world = (index·s + t)·S + T
      std::vector<double> s(n, 1.0), t(n, 0.0);
      for (std::size_t i = 0; i < n; ++i) {
        if (!ds.scale.empty()) s[i] = ds.scale[i];
        if (!ds.translation.empty()) t[i] = ds.translation[i];
        if (!msScale.empty()) {
          s[i] *= msScale[i];
          t[i] *= msScale[i];
        }
        if (!msTranslation.empty()) t[i] += msTranslation[i];
        if (!(s[i] > 0.0)) fail(where, "dataset '" + ds.path + "': scale " + std::to_string(s[i]) + " is not positive");
      }
      ds.scale = s;
      ds.translation = t;
    }
    out.datasets.push_back(ds);
  }
  return out;
}

std::optional<double> micrometresPerUnit(const std::string& unit) {
  static const std::pair<const char*, double> kUnits[] = {
      {"micrometer", 1.0}, {"micron", 1.0},     {"um", 1.0},        {"µm", 1.0},
      {"nanometer", 1e-3}, {"nm", 1e-3},        {"angstrom", 1e-4}, {"millimeter", 1e3},
      {"mm", 1e3},         {"centimeter", 1e4}, {"meter", 1e6},     {"picometer", 1e-6}};
  for (const auto& [name, f] : kUnits) {
    if (unit == name) return f;
  }
  return std::nullopt;
}

}  // namespace unfurl::volume::zarr
