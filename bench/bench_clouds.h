// What the encoder and matcher benches run on, found at run time: the shipped fruitlet model
// (pipeline/matcher/model_path.h), its golden pairs' fruitlet clouds (clouds of the orchard
// generator's captures, extracted by the pipeline) and the source tree of the PyTorch peers.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "pomona/matcher.h"

namespace pomona::bench {

// The clouds the encoder bench encodes: pomona-bench reads a dataset's extracted clouds when
// $POMONA_BENCH_CLOUDS names one (bench_clouds_dataset.cpp), every bench binary falls back to
// GoldenClouds (bench_clouds_core.cpp for pomona-core-bench, the pack's).
const std::vector<Cloud>& BenchClouds();
// The shipped fruitlet model's golden clouds, repeated in order up to n (empty without the model).
std::vector<Cloud> GoldenClouds(size_t n);
// pomona_assoc.safetensors where the models are found, or "" (the benches that need it skip).
std::string ShippedModel();
// The source tree (bench/*_torch_bench.py, tools/train): $POMONA_SOURCE_DIR, else the nearest
// folder above the bench binary that holds them; absent in a pack.
std::optional<std::string> SourceDir();

}  // namespace pomona::bench
