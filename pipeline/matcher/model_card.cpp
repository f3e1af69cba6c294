// ConfigFromModelCard (matcher_config.h): the model card's JSON, written by
// tools/train/export.py, over MatcherConfig's defaults.
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "pomona/matcher_config.h"

namespace pomona {

namespace {
Result<MatcherConfig> FromCard(const nlohmann::json& j) {
  MatcherConfig c;
  if (j.contains("threshold") && j["threshold"].is_number()) c.threshold = j["threshold"].get<float>();
  if (!j.contains("config")) return c;
  const auto& k = j["config"];
  auto u = [&](const char* name, uint32_t& v) {
    if (k.contains(name)) v = k[name].get<uint32_t>();
  };
  u("d_model", c.d_model);
  u("n_heads", c.n_heads);
  u("n_layers", c.n_layers);
  u("ffn_mult", c.ffn_mult);
  u("max_tokens", c.max_tokens);
  u("shape_dim", c.shape_dim);
  if (k.contains("encoder_channels")) c.encoder_channels = k["encoder_channels"].get<std::vector<uint32_t>>();
  if (k.contains("voxel_size")) c.voxel_size = k["voxel_size"].get<double>();
  if (k.contains("pos_scale")) c.pos_scale = k["pos_scale"].get<float>();
  if (k.contains("layernorm_eps")) c.layernorm_eps = k["layernorm_eps"].get<float>();
  if (k.contains("use_shape")) c.use_shape = k["use_shape"].get<bool>();
  if (k.contains("use_pos")) c.use_pos = k["use_pos"].get<bool>();
  if (k.contains("pos_mode")) {
    const std::string m = k["pos_mode"].get<std::string>();
    if (m != "median_z" && m != "box") return Fail("model card: pos_mode " + m + " is not median_z or box");
    c.pos_box = m == "box";
  }
  if (k.contains("pos_norm")) {
    const std::string m = k["pos_norm"].get<std::string>();
    if (m != "none" && m != "image_rms") return Fail("model card: pos_norm " + m + " is not none or image_rms");
    c.pos_norm_rms = m == "image_rms";
  }
  if (k.contains("view_rotations_deg")) {
    const auto& v = k["view_rotations_deg"];
    if (!v.is_array() || v.empty()) return Fail("model card: view_rotations_deg is not a non-empty list of angles");
    for (const auto& d : v) {
      if (!d.is_number() || !std::isfinite(d.get<double>()))
        return Fail("model card: view_rotations_deg holds " + d.dump() + ", not a finite angle");
      c.view_rotations_deg.push_back(d.get<double>());
    }
  }
  if (k.contains("assignment")) {
    const std::string m = k["assignment"].get<std::string>();
    if (m != "mutual" && m != "optimal") return Fail("model card: assignment " + m + " is not mutual or optimal");
    c.optimal_assignment = m == "optimal";
  }
  return c;
}
}  // namespace

Result<MatcherConfig> ConfigFromModelCard(const std::string& text) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    return Fail(std::string("model card is not JSON: ") + e.what());
  }
  // A field of the wrong type (a string where a count goes, say) is a bad card, not a crash.
  try {
    return FromCard(j);
  } catch (const nlohmann::json::exception& e) {
    return Fail(std::string("model card: ") + e.what());
  }
}

}  // namespace pomona
