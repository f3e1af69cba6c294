// Comparing season-store dumps (SeasonStore::Dump) in tests.
#pragma once
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <string>

namespace pomona::test {

// Two store dumps hold the same content: every token equal, numbers to 1e-5 relative. A score
// computed for fruitlets encoded in another batch (after a restart, or by the other process)
// can differ in its last bits: the batch sets the GEMMs' shapes, and so their summation order.
inline ::testing::AssertionResult SameStore(const std::string& got, const std::string& want) {
  std::istringstream g(got), w(want);
  std::string a, b;
  for (size_t line = 1; std::getline(g, a) && std::getline(w, b); ++line) {
    std::istringstream ta(a), tb(b);
    std::string x, y;
    while (true) {
      const bool more_a = bool(ta >> x), more_b = bool(tb >> y);
      if (!more_a && !more_b) break;
      char* ea = nullptr;
      char* eb = nullptr;
      const double u = more_a ? std::strtod(x.c_str(), &ea) : 0, v = more_b ? std::strtod(y.c_str(), &eb) : 0;
      const bool numbers = more_a && more_b && *ea == 0 && *eb == 0 && ea != x.c_str() && eb != y.c_str();
      if (numbers ? std::fabs(u - v) > 1e-5 * std::max(1.0, std::fabs(v)) : !(more_a && more_b && x == y))
        return ::testing::AssertionFailure() << "line " << line << ":\n  got  " << a << "\n  want " << b;
    }
  }
  if (std::count(got.begin(), got.end(), '\n') != std::count(want.begin(), want.end(), '\n'))
    return ::testing::AssertionFailure() << "dumps of different lengths:\n" << got << "\nwant\n" << want;
  return ::testing::AssertionSuccess();
}

}  // namespace pomona::test
