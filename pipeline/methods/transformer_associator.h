// The paper's model (pipeline/matcher, the lean core) behind the Associator interface.
#pragma once
#include <memory>
#include <string>

#include "pipeline/assoc/associator.h"
#include "runtime/context.h"
#include "runtime/result.h"

namespace pomona {

// model / ablation / scans as ResolveModelPath (pipeline/matcher/model_path.h); ctx: the
// caller's device context (null: one is made).
Result<std::unique_ptr<Associator>> MakeTransformerAssociator(const std::string& model, const std::string& ablation,
                                                              std::shared_ptr<Context> ctx = nullptr,
                                                              bool scans = false);

}  // namespace pomona
