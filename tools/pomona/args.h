// Tiny option parser shared by the subcommands: positional arguments, --flag, --key VALUE
// and --key=VALUE; unknown options are usage errors.
#pragma once
#include <map>
#include <set>
#include <string>
#include <vector>

#include "pipeline/methods/methods.h"
#include "pipeline/stereo/sgbm.h"
#include "runtime/result.h"

namespace pomona::cli {

class Args {
 public:
  // `options` take a value, `flags` do not.
  Args(const std::vector<std::string>& argv, std::set<std::string> options, std::set<std::string> flags);
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  bool has(const std::string& k) const { return values_.count(k) > 0; }
  std::string get(const std::string& k, const std::string& def = "") const;
  const std::vector<std::string>& positional() const { return positional_; }
  // The option as a whole number >= min (def when absent); "--k needs an integer >= min" if not.
  Result<long long> integer(const std::string& k, long long def, long long min) const;

 private:
  std::map<std::string, std::string> values_;
  std::vector<std::string> positional_;
  std::string error_;
};

// --method, --model, --ablation, --params, --threads as every association command takes them.
AssociatorOptions MethodOptions(const Args& args);

// --matcher census|opencv (census when absent): the stereo front end's semi-global matcher.
Result<StereoMatcher> MatcherOption(const Args& args);

}  // namespace pomona::cli
