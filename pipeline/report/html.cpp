#include "pipeline/report/html.h"

#include <cmath>
#include <cstdio>

namespace pomona::html {

std::string Escape(const std::string& s) {
  std::string o;
  o.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      case '\'': o += "&#39;"; break;
      default: o += c;
    }
  }
  return o;
}

std::string Num(std::optional<double> v, int digits) {
  if (!v || !std::isfinite(*v)) return "&ndash;";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, *v);
  return buf;
}

std::string Page(const std::string& title, const std::string& body) {
  static const char* kStyle =
      "body{font-family:sans-serif;margin:1.5em auto;max-width:1100px;color:#222;padding:0 1em}"
      "h1{font-size:1.6em}h2{font-size:1.25em;margin-top:1.6em;border-bottom:1px solid #ccc}"
      "table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:.2em .6em;text-align:right}"
      "th{background:#f2f2f2}td.k,th.k{text-align:left}"
      ".persist{color:#1f6f3f}.drop{color:#b02020}.unknown{color:#777}"
      ".shots{display:flex;flex-wrap:wrap;gap:.8em}.shot{border:1px solid #ddd;padding:.3em;margin:0;font-size:.85em}"
      ".shot img,.shot svg{display:block;max-width:360px}"
      "nav a{margin-right:1em}dl.overview{display:grid;grid-template-columns:max-content auto;gap:.2em 1.2em}"
      "dl.overview dt{font-weight:bold}dl.overview dd{margin:0}";
  return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + Escape(title) +
         "</title>\n<style>" + kStyle + "</style>\n<link rel=\"icon\" href=\"data:,\"></head>\n<body>\n" + body +
         "\n</body></html>\n";
}

}  // namespace pomona::html
