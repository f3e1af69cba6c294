#include "runtime/spirv_reflect.h"

#include <algorithm>
#include <map>
#include <set>

namespace pomona {
namespace {

// The SPIR-V opcodes, decorations and storage classes read here (SPIR-V spec, section 3).
enum : uint32_t {
  kOpName = 5, kOpMemberName = 6, kOpTypeInt = 21, kOpTypeFloat = 22, kOpTypeVector = 23,
  kOpTypeImage = 25, kOpTypeSampledImage = 27, kOpTypeArray = 28, kOpTypeRuntimeArray = 29,
  kOpTypeStruct = 30, kOpTypePointer = 32, kOpVariable = 59, kOpDecorate = 71, kOpMemberDecorate = 72,
  kDecorationNonWritable = 24, kDecorationNonReadable = 25, kDecorationBinding = 33, kDecorationOffset = 35,
  kStoragePushConstant = 9,
};

std::string LiteralString(std::span<const uint32_t> w) {
  std::string s;
  for (uint32_t word : w)
    for (int b = 0; b < 4; ++b) {
      const char c = char((word >> (8 * b)) & 0xFF);
      if (!c) return s;
      s.push_back(c);
    }
  return s;
}

}  // namespace

Result<ShaderInterface> ReflectShader(std::span<const uint32_t> words) {
  if (words.size() < 5 || words[0] != 0x07230203u) return Fail("not SPIR-V (bad magic number)");
  std::map<uint32_t, uint32_t> scalar_bytes;                 // type id -> bytes (scalars, vectors)
  std::map<uint32_t, std::vector<uint32_t>> struct_members;  // struct id -> member type ids
  std::map<uint32_t, uint32_t> pointee;                      // pointer type id -> pointee id
  std::map<std::pair<uint32_t, uint32_t>, uint32_t> offsets; // (struct, member) -> byte offset
  std::map<std::pair<uint32_t, uint32_t>, std::string> names;
  std::map<uint32_t, uint32_t> binding_of;                   // variable id -> binding
  std::map<uint32_t, uint32_t> variable_type;                // variable id -> pointer type id
  std::map<uint32_t, uint32_t> element;                      // array type id -> element type id
  std::set<uint32_t> sampled;                                // sampled image types (read-only)
  std::map<uint32_t, uint8_t> denied;                        // id -> access bits its decorations deny
  std::map<uint32_t, std::map<uint32_t, uint8_t>> member_denied;  // struct id -> member -> denied bits
  uint32_t push_pointer_type = 0;
  for (size_t i = 5; i < words.size();) {
    const uint32_t op = words[i] & 0xFFFF, n = words[i] >> 16;
    if (n == 0 || i + n > words.size()) return Fail("truncated SPIR-V instruction");
    const auto a = words.subspan(i + 1, n - 1);
    switch (op) {
      case kOpMemberName:
        if (a.size() >= 3) names[{a[0], a[1]}] = LiteralString(a.subspan(2));
        break;
      case kOpTypeInt:
      case kOpTypeFloat:
        if (a.size() >= 2) scalar_bytes[a[0]] = a[1] / 8;
        break;
      case kOpTypeVector:
        if (a.size() >= 3 && scalar_bytes.count(a[1])) scalar_bytes[a[0]] = scalar_bytes[a[1]] * a[2];
        break;
      case kOpTypeStruct:
        if (!a.empty()) struct_members[a[0]] = std::vector<uint32_t>(a.begin() + 1, a.end());
        break;
      case kOpTypePointer:
        if (a.size() >= 3) pointee[a[0]] = a[2];
        break;
      case kOpTypeImage:  // result, sampled type, dim, depth, arrayed, ms, sampled (1: with a sampler)
        if (a.size() >= 7 && a[6] == 1) sampled.insert(a[0]);
        break;
      case kOpTypeSampledImage:
        if (a.size() >= 2) sampled.insert(a[0]);
        break;
      case kOpTypeArray:
      case kOpTypeRuntimeArray:
        if (a.size() >= 2) element[a[0]] = a[1];
        break;
      case kOpVariable:
        if (a.size() >= 3 && a[2] == kStoragePushConstant) push_pointer_type = a[0];
        if (a.size() >= 2) variable_type[a[1]] = a[0];
        break;
      case kOpDecorate:
        if (a.size() >= 3 && a[1] == kDecorationBinding) binding_of[a[0]] = a[2];
        if (a.size() >= 2 && a[1] == kDecorationNonWritable) denied[a[0]] |= kAccessWrite;
        if (a.size() >= 2 && a[1] == kDecorationNonReadable) denied[a[0]] |= kAccessRead;
        break;
      case kOpMemberDecorate:
        if (a.size() >= 4 && a[2] == kDecorationOffset) offsets[{a[0], a[1]}] = a[3];
        if (a.size() >= 3 && a[2] == kDecorationNonWritable) member_denied[a[0]][a[1]] |= kAccessWrite;
        if (a.size() >= 3 && a[2] == kDecorationNonReadable) member_denied[a[0]][a[1]] |= kAccessRead;
        break;
      default:
        break;
    }
    i += n;
  }
  // Each binding's access: what its variable's decorations, all of its block's members'
  // decorations, or a sampled image type (read-only) leave of read | write.
  std::map<uint32_t, uint8_t> access;
  for (const auto& [var, binding] : binding_of) {
    uint8_t deny = denied.count(var) ? denied[var] : 0;
    uint32_t type = pointee.count(variable_type[var]) ? pointee[variable_type[var]] : 0;
    while (element.count(type)) type = element[type];
    if (sampled.count(type)) deny |= kAccessWrite;
    if (struct_members.count(type) && !struct_members[type].empty()) {
      uint8_t all = kAccessReadWrite;
      for (uint32_t m = 0; m < struct_members[type].size(); ++m)
        all &= member_denied.count(type) && member_denied[type].count(m) ? member_denied[type][m] : 0;
      deny |= all;
    }
    access[binding] |= uint8_t(kAccessReadWrite & ~deny);  // a binding two variables share: either's
  }
  ShaderInterface out;
  for (const auto& [binding, bits] : access) {
    out.bindings.push_back(binding);
    out.access.push_back(bits);
  }
  if (!push_pointer_type) return out;
  const uint32_t block = pointee.count(push_pointer_type) ? pointee[push_pointer_type] : 0;
  if (!struct_members.count(block)) return Fail("push-constant variable is not a struct");
  const auto& members = struct_members[block];
  std::vector<std::pair<uint32_t, std::string>> by_offset;
  for (uint32_t m = 0; m < members.size(); ++m) {
    if (!scalar_bytes.count(members[m])) return Fail("push-constant member " + std::to_string(m) + " is not a scalar or vector");
    const uint32_t off = offsets.count({block, m}) ? offsets[{block, m}] : 0;
    out.push_bytes = std::max(out.push_bytes, off + scalar_bytes[members[m]]);
    by_offset.push_back({off, names.count({block, m}) ? names[{block, m}] : std::string()});
  }
  std::sort(by_offset.begin(), by_offset.end());
  for (auto& [off, name] : by_offset) out.push_fields.push_back(name);
  if (std::any_of(out.push_fields.begin(), out.push_fields.end(), [](auto& s) { return s.empty(); })) out.push_fields.clear();
  return out;
}

}  // namespace pomona
