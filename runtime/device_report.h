// The device list as JSON (`pomona devices --json`, `pomona-core-info`): one object per device
// with its capability record, "selected" marking the one Context::Create would pick.
#pragma once
#include <string>

#include "runtime/context.h"

namespace pomona {

std::string DevicesJson(const Context::Listing& listing, int indent = 2);

}  // namespace pomona
