// Where the shipped association model is found: an explicit --model, else $POMONA_MODEL,
// else the installed share/pomona/models beside the binary, else the models/ folder of the
// source tree the binary was built from. Ablation models are named
// pomona_assoc_<ablation>.safetensors beside the main one; scans (laser-scanned plants, not
// fruitlet stereo) default to the plant model pomona_plants.safetensors.
#pragma once
#include <memory>
#include <string>

#include "pipeline/assoc/associator.h"
#include "runtime/context.h"
#include "runtime/result.h"

namespace pomona {

Result<std::string> ResolveModelPath(const std::string& model, const std::string& ablation, bool scans = false);
// ctx: the caller's device context (null: one is made).
Result<std::unique_ptr<Associator>> MakeTransformerAssociator(const std::string& model, const std::string& ablation,
                                                              std::shared_ptr<Context> ctx = nullptr,
                                                              bool scans = false);

}  // namespace pomona
