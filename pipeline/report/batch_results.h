// `pomona batch` results read back as an association method, so that the season report (and
// growth) can be drawn from a finished batch run without associating again: each pair is
// answered from the results file's line for it. Batch pairs are captures of different days;
// a same-date link (a second shot of a date) is answered with no matches, so that shot joins
// no track and each date's diameters come from its primary shot.
#pragma once
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "pipeline/assoc/associator.h"

namespace pomona {

class BatchResults : public Associator {
 public:
  // Reads RESULTS.jsonl (one line per pair, as batch writes them; a torn last line is refused).
  static Result<std::unique_ptr<BatchResults>> Load(const std::string& path);
  // Which capture (and date) each cloud is: the clouds the pairs will point at.
  void Name(const ClusterCloud* cloud, std::string capture, std::string date) {
    names_[cloud] = {std::move(capture), std::move(date)};
  }

  std::string name() const override { return method_.empty() ? "batch results" : method_ + " (batch results)"; }
  Result<std::vector<Association>> Run(const std::vector<CloudPair>& pairs) override;
  // The score of the match a_mask -> b_mask in the pair (a, b), either way round; none if unmatched.
  std::optional<float> Score(const std::string& a, const std::string& b, int a_mask, int b_mask) const;
  size_t size() const { return results_.size(); }
  // Cross-day links with no line for their pair (batch ran other pairs), answered with no match.
  size_t missing() const { return missing_; }

 private:
  // The pair's association oriented as (a, b), found either way round; none without a line.
  std::optional<Association> Find(const std::string& a, const std::string& b) const;

  std::string path_, method_;
  std::map<std::pair<std::string, std::string>, Association> results_;  // (a, b) -> association
  std::map<const ClusterCloud*, std::pair<std::string, std::string>> names_;  // (capture, date)
  size_t missing_ = 0;
};

}  // namespace pomona
