#include "pipeline/methods/methods.h"

#include "pipeline/baselines/baselines.h"
#include "pipeline/methods/transformer_associator.h"

namespace pomona {

bool UsesDevice(const AssociatorOptions& o) { return o.method == "transformer"; }

std::string MethodName(const Associator& method, const AssociatorOptions& o) {
  return method.name() + (o.ablation.empty() ? "" : " (" + o.ablation + ")");
}

Result<std::unique_ptr<Associator>> MakeAssociator(const AssociatorOptions& o, std::shared_ptr<Context> ctx) {
  if (o.method == "transformer") return MakeTransformerAssociator(o.model, o.ablation, std::move(ctx), o.scans);
  if (o.method == "icp") {
    POMONA_ASSIGN(IcpAssocParams p, LoadIcpParams(o.params));
    return MakeIcpAssociator(p, o.threads);
  }
  if (o.method == "desc") {
    POMONA_ASSIGN(DescAssocParams p, LoadDescParams(o.params));
    return MakeDescAssociator(p, o.threads);
  }
  if (o.method == "feat") {
    if (o.scans) return Fail("method 'feat' matches image features, and scan captures have no images (use transformer, icp or desc)");
    POMONA_ASSIGN(FeatAssocParams p, LoadFeatParams(o.params));
    return MakeFeatAssociator(p, o.threads);
  }
  return Fail("unknown association method '" + o.method + "' (available: transformer, icp, desc, feat)");
}

}  // namespace pomona
