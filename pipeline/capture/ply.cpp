#include "pomona/ply.h"

#include <cstring>
#include <limits>
#include <sstream>

#include "pipeline/capture/file_util.h"

namespace pomona {
namespace {

int TypeSize(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

double ReadBinary(const char* p, const std::string& t) {
  if (t == "float" || t == "float32") { float v; std::memcpy(&v, p, 4); return v; }
  if (t == "double" || t == "float64") { double v; std::memcpy(&v, p, 8); return v; }
  if (t == "int" || t == "int32") { int32_t v; std::memcpy(&v, p, 4); return v; }
  if (t == "uint" || t == "uint32") { uint32_t v; std::memcpy(&v, p, 4); return v; }
  if (t == "short" || t == "int16") { int16_t v; std::memcpy(&v, p, 2); return v; }
  if (t == "ushort" || t == "uint16") { uint16_t v; std::memcpy(&v, p, 2); return v; }
  if (t == "char" || t == "int8") return static_cast<int8_t>(*p);
  return static_cast<uint8_t>(*p);
}

// An instance id: false unless v lies in int's range (not NaN, 1e20 or a uint 4e9).
bool ToInstance(double v, int* id) {
  if (!(v >= std::numeric_limits<int>::min() && v <= std::numeric_limits<int>::max())) return false;
  *id = static_cast<int>(v);
  return true;
}

struct Property {
  std::string type, name;
  int offset = 0;
};

}  // namespace

Result<PlyCloud> ReadPly(const std::string& path) {
  POMONA_ASSIGN(std::string bytes, ReadTextFile(path));
  if (bytes.compare(0, 4, "ply\n") != 0 && bytes.compare(0, 5, "ply\r\n") != 0) return Fail(path + ": not a PLY file (no 'ply' magic)");
  size_t end = bytes.find("end_header");
  if (end == std::string::npos) return Fail(path + ": PLY header has no end_header");
  size_t data = bytes.find('\n', end);
  if (data == std::string::npos) return Fail(path + ": PLY header has no end_header line end");
  ++data;
  std::istringstream header(bytes.substr(0, end));
  PlyCloud cloud;
  std::string line, format;
  long long count = -1;
  bool in_vertex = false, vertex_seen = false;
  std::vector<Property> props;
  int stride = 0;
  std::getline(header, line);  // "ply"
  while (std::getline(header, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string kw;
    ls >> kw;
    if (kw == "format") {
      ls >> format;
    } else if (kw == "comment") {
      cloud.comments.push_back(line.size() > 8 ? line.substr(8) : "");
    } else if (kw == "element") {
      std::string name;
      long long n = -1;
      ls >> name >> n;
      if (vertex_seen && in_vertex) in_vertex = false;
      if (name == "vertex") {
        if (n < 0) return Fail(path + ": PLY vertex count is missing or negative");
        count = n;
        in_vertex = vertex_seen = true;
      } else if (!vertex_seen) {
        return Fail(path + ": PLY element '" + name + "' before the vertices is not supported");
      }
    } else if (kw == "property" && in_vertex) {
      Property p;
      ls >> p.type >> p.name;
      if (p.type == "list") return Fail(path + ": PLY vertex list property is not supported");
      int sz = TypeSize(p.type);
      if (!sz) return Fail(path + ": PLY property type '" + p.type + "' is unknown");
      p.offset = stride;
      stride += sz;
      props.push_back(p);
    }
  }
  if (count < 0) return Fail(path + ": PLY has no vertex element");
  int ix = -1, iy = -1, iz = -1, ii = -1;
  for (int i = 0; i < static_cast<int>(props.size()); ++i) {
    const auto& n = props[i].name;
    if (n == "x") ix = i;
    if (n == "y") iy = i;
    if (n == "z") iz = i;
    if (n == "instance") ii = i;
  }
  if (ix < 0 || iy < 0 || iz < 0) return Fail(path + ": PLY vertices lack x, y or z");
  // Every vertex takes at least one data byte (binary or ASCII), so a larger count is truncated.
  if (static_cast<unsigned long long>(count) > bytes.size() - data)
    return Fail(path + ": PLY data truncated (" + std::to_string(count) + " vertices declared)");
  cloud.points.resize(count);
  cloud.instance.assign(count, -1);
  if (format == "binary_little_endian") {
    if (bytes.size() - data < static_cast<size_t>(count) * stride)
      return Fail(path + ": PLY data truncated (" + std::to_string(count) + " vertices declared)");
    const char* base = bytes.data() + data;
    for (long long k = 0; k < count; ++k) {
      const char* v = base + k * stride;
      cloud.points[k] = {static_cast<float>(ReadBinary(v + props[ix].offset, props[ix].type)),
                         static_cast<float>(ReadBinary(v + props[iy].offset, props[iy].type)),
                         static_cast<float>(ReadBinary(v + props[iz].offset, props[iz].type))};
      if (ii >= 0 && !ToInstance(ReadBinary(v + props[ii].offset, props[ii].type), &cloud.instance[k]))
        return Fail(path + ": PLY instance id of vertex " + std::to_string(k) + " is not an int");
    }
  } else if (format == "ascii") {
    std::istringstream in(bytes.substr(data));
    std::vector<double> vals(props.size());
    for (long long k = 0; k < count; ++k) {
      for (auto& v : vals)
        if (!(in >> v)) return Fail(path + ": PLY ascii data truncated or not numeric at vertex " + std::to_string(k));
      cloud.points[k] = {static_cast<float>(vals[ix]), static_cast<float>(vals[iy]), static_cast<float>(vals[iz])};
      if (ii >= 0 && !ToInstance(vals[ii], &cloud.instance[k]))
        return Fail(path + ": PLY instance id of vertex " + std::to_string(k) + " is not an int");
    }
  } else {
    return Fail(path + ": PLY format '" + format + "' is not supported (binary_little_endian or ascii)");
  }
  return cloud;
}

Status WritePly(const std::string& path, const PlyCloud& cloud) {
  if (cloud.instance.size() != cloud.points.size())
    return Fail(path + ": cloud has " + std::to_string(cloud.points.size()) + " points but " +
                std::to_string(cloud.instance.size()) + " instance ids");
  std::string out = "ply\nformat binary_little_endian 1.0\n";
  for (const auto& c : cloud.comments) {
    std::string one = c;
    for (char& ch : one)
      if (ch == '\n' || ch == '\r') ch = ' ';  // a comment must stay one header line
    out += "comment " + one + "\n";
  }
  out += "element vertex " + std::to_string(cloud.points.size()) +
         "\nproperty float x\nproperty float y\nproperty float z\nproperty int instance\nend_header\n";
  const size_t head = out.size();
  out.resize(head + cloud.points.size() * 16);
  char* p = out.data() + head;
  for (size_t k = 0; k < cloud.points.size(); ++k, p += 16) {
    const float xyz[3] = {cloud.points[k].x, cloud.points[k].y, cloud.points[k].z};
    const int32_t id = cloud.instance[k];
    std::memcpy(p, xyz, 12);
    std::memcpy(p + 12, &id, 4);
  }
  return WriteFileAtomic(path, out);
}

}  // namespace pomona
