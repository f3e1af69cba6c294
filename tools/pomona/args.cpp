#include "tools/pomona/args.h"

#include <cstdlib>

namespace pomona::cli {

Args::Args(const std::vector<std::string>& argv, std::set<std::string> options, std::set<std::string> flags) {
  for (size_t i = 0; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    if (a.size() < 2 || a[0] != '-') {
      positional_.push_back(a);
      continue;
    }
    std::string key = a, value;
    const bool inline_value = a.find('=') != std::string::npos;
    if (inline_value) {
      key = a.substr(0, a.find('='));
      value = a.substr(a.find('=') + 1);
    }
    if (key == "-h") key = "--help";
    if (flags.count(key) || key == "--help") {
      values_[key] = "1";
    } else if (options.count(key)) {
      if (!inline_value) {
        if (i + 1 >= argv.size()) {
          error_ = "option " + key + " needs a value";
          return;
        }
        value = argv[++i];
      }
      values_[key] = value;
    } else {
      error_ = "unknown option '" + key + "'";
      return;
    }
  }
}

std::string Args::get(const std::string& k, const std::string& def) const {
  auto it = values_.find(k);
  return it == values_.end() ? def : it->second;
}

Result<long long> Args::integer(const std::string& k, long long def, long long min) const {
  if (!has(k)) return def;
  const std::string s = get(k);
  char* end = nullptr;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (s.empty() || *end || v < min) return Fail(k + " needs an integer >= " + std::to_string(min) + ", got '" + s + "'");
  return v;
}

AssociatorOptions MethodOptions(const Args& args) {
  AssociatorOptions o;
  o.method = args.get("--method", "transformer");
  o.model = args.get("--model");
  o.ablation = args.get("--ablation");
  o.params = args.get("--params");
  o.threads = std::atoi(args.get("--threads", "0").c_str());
  return o;
}

Result<StereoMatcher> MatcherOption(const Args& args) {
  const std::string m = args.has("--matcher") ? args.get("--matcher") : "census";
  if (m == "census") return StereoMatcher::kCensus;
  if (m == "opencv") return StereoMatcher::kOpenCv;
  return Fail("--matcher is census or opencv, not '" + m + "'");
}

}  // namespace pomona::cli
