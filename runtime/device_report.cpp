#include "runtime/device_report.h"

#include <nlohmann/json.hpp>

namespace pomona {

std::string DevicesJson(const Context::Listing& listing, int indent) {
  auto arr = nlohmann::json::array();
  for (const auto& c : listing.devices) {
    arr.push_back({{"index", c.index},
                   {"name", c.name},
                   {"type", ToString(c.type)},
                   {"selected", c.index == listing.selected},
                   {"vendor_id", c.vendor_id},
                   {"device_id", c.device_id},
                   {"api_version", c.api_version},
                   {"driver", c.driver},
                   {"subgroup_size", c.subgroup_size},
                   {"min_subgroup_size", c.min_subgroup_size},
                   {"max_subgroup_size", c.max_subgroup_size},
                   {"fp16", c.fp16},
                   {"int8", c.int8},
                   {"storage16", c.storage16},
                   {"coop_matrix", c.coop_matrix},
                   {"bf16", c.bf16},
                   {"shared_memory_bytes", c.shared_memory_bytes},
                   {"max_workgroup_invocations", c.max_workgroup_invocations},
                   {"max_workgroup_size", {c.max_workgroup_size[0], c.max_workgroup_size[1], c.max_workgroup_size[2]}},
                   {"max_storage_buffer_range", c.max_storage_buffer_range},
                   {"min_storage_buffer_offset_alignment", c.min_storage_buffer_offset_alignment},
                   {"device_local_bytes", c.device_local_bytes},
                   {"timestamps", c.timestamps},
                   {"timestamp_period_ns", c.timestamp_period_ns}});
  }
  return arr.dump(indent);
}

}  // namespace pomona
