// Matcher: the paper's transformer matcher loaded from an exported model (safetensors), run on
// pairs of fruitlet clusters' clouds already in memory; MatcherConfig from the model card.
#pragma once
#include "pipeline/matcher/matcher.h"
