// Every association method behind one factory: the transformer (pipeline/matcher) and the
// baselines (pipeline/baselines), chosen by name, so batch runs and evaluation treat them alike.
#pragma once
#include <memory>
#include <string>

#include "pipeline/assoc/associator.h"
#include "pomona/associator_options.h"
#include "runtime/context.h"

namespace pomona {

// Whether the method runs on a device (the transformer) and so wants the process's Context.
bool UsesDevice(const AssociatorOptions& options);

// The method's name as reports give it: the associator's, with the ablation in brackets.
std::string MethodName(const Associator& method, const AssociatorOptions& options);

// ctx: the process's device context for the transformer (one per process); null makes one.
Result<std::unique_ptr<Associator>> MakeAssociator(const AssociatorOptions& options,
                                                   std::shared_ptr<Context> ctx = nullptr);

}  // namespace pomona
