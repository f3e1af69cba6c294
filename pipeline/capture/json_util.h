// nlohmann::json parsing without exceptions leaking: a parse or type error becomes a one-line
// error naming the file. Internal to pipeline/ (nlohmann is a private dependency).
#pragma once
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <type_traits>
#include <vector>

#include "pipeline/capture/file_util.h"
#include "runtime/result.h"

namespace pomona {

inline Result<nlohmann::json> ReadJson(const std::string& path) {
  POMONA_ASSIGN(std::string text, ReadTextFile(path));
  auto j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded()) return Fail(path + ": not valid JSON");
  return j;
}

// A number an integer field cannot hold; a nlohmann exception, so JsonGuard reports it.
struct JsonRangeError : nlohmann::json::exception {
  explicit JsonRangeError(const std::string& what) : nlohmann::json::exception(406, what.c_str()) {}
};

template <typename T>
struct IsIntVector : std::false_type {};
template <typename E>
struct IsIntVector<std::vector<E>> : std::bool_constant<std::is_integral_v<E> && !std::is_same_v<E, bool>> {};

// j.get<T>(), except that a float an integer T (or a vector of them) cannot hold, out of range
// or NaN, throws JsonRangeError instead of going through nlohmann's undefined float-to-int cast.
template <typename T>
T JsonGet(const nlohmann::json& j) {
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    if (j.is_number_float()) {
      const double d = j.get<double>();
      if (!(d > static_cast<double>(std::numeric_limits<T>::min()) - 1 &&
            d < static_cast<double>(std::numeric_limits<T>::max()) + 1))
        throw JsonRangeError("number " + j.dump() + " does not fit an integer");
    }
  } else if constexpr (IsIntVector<T>::value) {
    if (j.is_array()) {
      T v;
      for (const auto& e : j) v.push_back(JsonGet<typename T::value_type>(e));
      return v;
    }
  }
  return j.get<T>();
}

// Runs fn, turning a nlohmann type/key error into "<path>: <what>".
template <typename T>
Result<T> JsonGuard(const std::string& path, const std::function<Result<T>()>& fn) {
  try {
    return fn();
  } catch (const nlohmann::json::exception& e) {
    std::string what = e.what();
    if (auto p = what.find("] "); p != std::string::npos) what = what.substr(p + 2);
    return Fail(path + ": " + what);
  }
}

inline Status WriteJson(const std::string& path, const nlohmann::json& j, int indent = 1) {
  return WriteFileAtomic(path, j.dump(indent) + "\n");
}

}  // namespace pomona
