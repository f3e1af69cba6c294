// An Association as the CLI writes it (associate's file, batch's lines): {matches: [{a_mask,
// b_mask, score}], unmatched_a, unmatched_b}. Apart from association.h so that nlohmann's
// headers stay out of the headers a library user includes.
#pragma once
#include <nlohmann/json_fwd.hpp>

#include "pipeline/assoc/association.h"

namespace pomona {

nlohmann::json ToJson(const Association& r);

}  // namespace pomona
