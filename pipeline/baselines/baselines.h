// Factories for the baseline associators (ICP-Assoc, Desc-Assoc, Feat-Assoc) and the helpers they share.
#pragma once
#include <functional>
#include <memory>
#include <string>

#include "pipeline/assoc/associator.h"
#include "pipeline/baselines/desc_assoc.h"
#include "pipeline/baselines/feat_assoc.h"
#include "pipeline/baselines/icp_assoc.h"

namespace pomona {

void ParallelFor(size_t n, int threads, const std::function<void(size_t)>& fn);
Result<IcpAssocParams> LoadIcpParams(const std::string& path);
std::unique_ptr<Associator> MakeIcpAssociator(const IcpAssocParams& p, int threads);
Result<DescAssocParams> LoadDescParams(const std::string& path);
std::unique_ptr<Associator> MakeDescAssociator(const DescAssocParams& p, int threads);
Result<FeatAssocParams> LoadFeatParams(const std::string& path);
std::unique_ptr<Associator> MakeFeatAssociator(const FeatAssocParams& p, int threads);

}  // namespace pomona
