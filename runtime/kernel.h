// Kernel: one compute pipeline made from an embedded SPIR-V shader, with its specialization
// constants (workgroup size, shapes) fixed at creation and its storage-buffer bindings
// 0..bindings-1 filled per dispatch by a Stream. Creation checks the spec against the shader's
// own interface (bindings, push-constant size and member names) on every backend.
#pragma once
#include <vulkan/vulkan.h>

#include <concepts>
#include <cstdint>
#include <type_traits>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "runtime/context.h"

namespace pomona {

// The SPIR-V words of a shader compiled into the library, by file stem ("gemm").
Result<std::span<const uint32_t>> EmbeddedShader(const std::string& name);
std::vector<std::string> EmbeddedShaderNames();

// An op's push constants are a struct of 32-bit fields that names them, in order, for the check
// against the shader's block:
//   struct Push { uint32_t n; float r2; uint32_t need; static constexpr const char* kFields = "n r2 need"; };
template <typename P>
concept PushConstants = std::is_trivially_copyable_v<P> && sizeof(P) % 4 == 0 && sizeof(P) <= 128 &&
                        requires { { P::kFields } -> std::convertible_to<const char*>; };

struct KernelSpec {
  std::string shader;               // file stem under shaders/
  uint32_t bindings = 1;            // storage buffers at binding 0..bindings-1
  uint32_t push_constant_bytes = 0; // at most 128
  std::vector<uint32_t> constants;  // specialization constants, constant_id 0..n-1 (32-bit each)
  std::vector<std::string> push_fields;  // the C++ struct's field names, in order
  // Per binding: VK_FORMAT_UNDEFINED (or past the end) a storage buffer, else a read-only uniform
  // texel buffer of that format (`samplerBuffer` in the shader), or where its bit of
  // storage_texels is set a storage texel buffer (`imageBuffer`, read and written).
  std::vector<VkFormat> texel_formats;
  uint64_t storage_texels = 0;

  // The spec of an op whose push constants are P: size and field names come from the type, and
  // Kernel::Create rejects a shader whose push block or bindings differ.
  template <PushConstants P>
  static KernelSpec For(std::string shader, uint32_t bindings, std::vector<uint32_t> constants = {}) {
    return {std::move(shader), bindings, uint32_t(sizeof(P)), std::move(constants), SplitFields(P::kFields)};
  }
  static std::vector<std::string> SplitFields(const char* names);
  KernelSpec& WithTexel(uint32_t binding, VkFormat format) & {
    if (texel_formats.size() <= binding) texel_formats.resize(binding + 1, VK_FORMAT_UNDEFINED);
    texel_formats[binding] = format;
    return *this;
  }
  KernelSpec&& WithTexel(uint32_t binding, VkFormat format) && { return std::move(WithTexel(binding, format)); }
  KernelSpec& WithStorageTexel(uint32_t binding, VkFormat format) & {
    storage_texels |= uint64_t{1} << binding;
    return WithTexel(binding, format);
  }
  bool storage_texel(uint32_t binding) const { return binding < 64 && (storage_texels >> binding & 1); }
  // The descriptor type of a binding.
  VkDescriptorType descriptor_type(uint32_t binding) const {
    return texel_format(binding) == VK_FORMAT_UNDEFINED ? VK_DESCRIPTOR_TYPE_STORAGE_BUFFER
           : storage_texel(binding)                     ? VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER
                                                        : VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
  }
  VkFormat texel_format(uint32_t binding) const {
    return binding < texel_formats.size() ? texel_formats[binding] : VK_FORMAT_UNDEFINED;
  }
};

// Bytes per texel of the formats texel bindings use (0 for any other).
uint32_t TexelBytes(VkFormat f);

class Kernel {
 public:
  static Result<std::shared_ptr<Kernel>> Create(std::shared_ptr<Context> ctx, const KernelSpec& spec);
  ~Kernel();
  Kernel(const Kernel&) = delete;
  Kernel& operator=(const Kernel&) = delete;

  const KernelSpec& spec() const { return spec_; }
  VkPipeline pipeline() const { return pipeline_; }
  VkPipelineLayout layout() const { return layout_; }
  VkDescriptorSetLayout set_layout() const { return set_layout_; }
  // How the shader accesses binding i (BindingAccess bits of runtime/spirv_reflect.h: a
  // `readonly` buffer or sampled texel buffer reads, a `writeonly` one writes, others both).
  uint8_t access(uint32_t binding) const { return binding < access_.size() ? access_[binding] : 3; }

 private:
  Kernel() = default;
  std::shared_ptr<Context> ctx_;
  KernelSpec spec_;
  std::vector<uint8_t> access_;
  VkShaderModule module_ = VK_NULL_HANDLE;
  VkDescriptorSetLayout set_layout_ = VK_NULL_HANDLE;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  VkPipeline pipeline_ = VK_NULL_HANDLE;
};

// Shorthand for float specialization constants.
uint32_t FloatBits(float f);

}  // namespace pomona
