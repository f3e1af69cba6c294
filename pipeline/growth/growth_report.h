// A GrowthReport (growth.h) as `pomona growth` writes it: the long-form CSV (one row per
// fruitlet and date), the JSON document (--json) and the plain-text summary. File writers go
// through WriteFileAtomic (capture/file_util.h): a temp sibling renamed once complete.
#pragma once
#include <nlohmann/json_fwd.hpp>
#include <string>

#include "pipeline/growth/growth.h"
#include "runtime/result.h"

namespace pomona {

// cluster,tag_id,fruitlet,date,diameter_mm,growth_mm_per_day,prediction
std::string GrowthCsv(const GrowthReport& report);
Status WriteGrowthCsv(const std::string& path, const GrowthReport& report);

// method: the associator's name; options: what the report was analysed with.
nlohmann::json GrowthJson(const GrowthReport& report, const std::string& method, const GrowthOptions& options);

// Per cluster the fruitlets' diameters by date, rate and fate, then the samples and totals
// (and the truth check where there was one). The report's notes are not included.
std::string GrowthSummary(const GrowthReport& report);

}  // namespace pomona
