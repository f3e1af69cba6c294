// Small HTML helpers for the season report's pages: escaping, numbers, and the page shell
// (inline style, no script, nothing fetched from anywhere but the report's own folder).
#pragma once
#include <optional>
#include <string>

namespace pomona::html {

// Text or attribute value with & < > " ' escaped.
std::string Escape(const std::string& s);
// A number with `digits` decimals; "–" when absent or not finite.
std::string Num(std::optional<double> v, int digits = 1);
// <!DOCTYPE html> ... <body> with the report's stylesheet, then `body`, then </body></html>.
std::string Page(const std::string& title, const std::string& body);

}  // namespace pomona::html
