#include "runtime/kernel.h"

#include <cstring>
#include <map>
#include <sstream>

#include "runtime/spirv_reflect.h"

namespace pomona {
namespace detail {
const std::map<std::string, std::span<const uint32_t>>& ShaderRegistry();
}

Result<std::span<const uint32_t>> EmbeddedShader(const std::string& name) {
  const auto& reg = detail::ShaderRegistry();
  auto it = reg.find(name);
  if (it == reg.end()) return Fail("no embedded shader named '" + name + "'");
  return it->second;
}

std::vector<std::string> EmbeddedShaderNames() {
  std::vector<std::string> names;
  for (const auto& [k, v] : detail::ShaderRegistry()) names.push_back(k);
  return names;
}

uint32_t TexelBytes(VkFormat f) {
  switch (f) {
    case VK_FORMAT_R32_SFLOAT: case VK_FORMAT_R32_UINT: return 4;
    case VK_FORMAT_R32G32B32A32_SFLOAT: case VK_FORMAT_R32G32B32A32_UINT: case VK_FORMAT_R32G32B32A32_SINT: return 16;
    default: return 0;
  }
}

uint32_t FloatBits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}

std::vector<std::string> KernelSpec::SplitFields(const char* names) {
  std::vector<std::string> out;
  std::istringstream in(names ? names : "");
  for (std::string f; in >> f;) out.push_back(f);
  return out;
}

namespace {

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& f : v) s += (s.empty() ? "" : " ") + f;
  return s;
}

// The spec against what the shader declares: a binding the spec does not provide, or a push
// block of another size or field order, would read garbage on the device.
Result<ShaderInterface> CheckInterface(const KernelSpec& spec, std::span<const uint32_t> words) {
  POMONA_ASSIGN(auto iface, ReflectShader(words));
  for (uint32_t b : iface.bindings)
    if (b >= spec.bindings)
      return Fail(spec.shader + ": the shader uses binding " + std::to_string(b) + ", the op provides " +
                  std::to_string(spec.bindings));
  if (iface.push_bytes != spec.push_constant_bytes)
    return Fail(spec.shader + ": the shader's push constants are " + std::to_string(iface.push_bytes) +
                " bytes, the op's " + std::to_string(spec.push_constant_bytes));
  if (!spec.push_fields.empty() && !iface.push_fields.empty() && spec.push_fields != iface.push_fields)
    return Fail(spec.shader + ": push constant fields '" + Join(iface.push_fields) + "' in the shader, '" +
                Join(spec.push_fields) + "' in the op");
  return iface;
}

}  // namespace

Result<std::shared_ptr<Kernel>> Kernel::Create(std::shared_ptr<Context> ctx, const KernelSpec& spec) {
  if (spec.push_constant_bytes > 128) return Fail(spec.shader + ": push constants over 128 bytes");
  for (uint32_t i = 0; i < spec.bindings; ++i)
    if (spec.texel_format(i) != VK_FORMAT_UNDEFINED && !TexelBytes(spec.texel_format(i)))
      return Fail(spec.shader + ": binding " + std::to_string(i) + " has a texel format the runtime does not know");
  // One pipeline per spec and context: the cache holds it while some op does.
  std::string key = spec.shader + "|" + std::to_string(spec.bindings) + "|" + std::to_string(spec.push_constant_bytes) +
                    "|" + Join(spec.push_fields) + "|" + std::to_string(spec.storage_texels);
  for (uint32_t c : spec.constants) key += "," + std::to_string(c);
  for (VkFormat f : spec.texel_formats) key += ";" + std::to_string(int(f));
  std::lock_guard<std::mutex> lock(ctx->kernels_mutex_);
  if (auto hit = ctx->kernels_[key].lock()) return hit;
  POMONA_ASSIGN(auto words, EmbeddedShader(spec.shader));
  POMONA_ASSIGN(auto iface, CheckInterface(spec, words));
  std::shared_ptr<Kernel> k(new Kernel());
  ctx->kernels_[key] = k;
  k->ctx_ = ctx;
  k->spec_ = spec;
  k->access_.assign(spec.bindings, 0);  // a binding the shader does not declare is not accessed
  for (size_t i = 0; i < iface.bindings.size(); ++i) k->access_[iface.bindings[i]] = iface.access[i];
  if (ctx->native()) return k;  // no pipeline: ops record host tasks instead (Stream::Host)
  VkDevice dev = ctx->device();

  VkShaderModuleCreateInfo smci{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  smci.codeSize = words.size_bytes();
  smci.pCode = words.data();
  POMONA_VK(vkCreateShaderModule(dev, &smci, nullptr, &k->module_), spec.shader + ": vkCreateShaderModule");

  std::vector<VkDescriptorSetLayoutBinding> binds(spec.bindings);
  for (uint32_t i = 0; i < spec.bindings; ++i) {
    binds[i].binding = i;
    binds[i].descriptorType = spec.descriptor_type(i);
    binds[i].descriptorCount = 1;
    binds[i].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
  }
  VkDescriptorSetLayoutCreateInfo dslci{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  dslci.bindingCount = spec.bindings;
  dslci.pBindings = binds.data();
  POMONA_VK(vkCreateDescriptorSetLayout(dev, &dslci, nullptr, &k->set_layout_), spec.shader + ": descriptor set layout");

  VkPushConstantRange pcr{VK_SHADER_STAGE_COMPUTE_BIT, 0, spec.push_constant_bytes};
  VkPipelineLayoutCreateInfo plci{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  plci.setLayoutCount = 1;
  plci.pSetLayouts = &k->set_layout_;
  plci.pushConstantRangeCount = spec.push_constant_bytes ? 1 : 0;
  plci.pPushConstantRanges = &pcr;
  POMONA_VK(vkCreatePipelineLayout(dev, &plci, nullptr, &k->layout_), spec.shader + ": pipeline layout");

  std::vector<VkSpecializationMapEntry> entries(spec.constants.size());
  for (uint32_t i = 0; i < entries.size(); ++i) entries[i] = {i, i * 4u, 4u};
  VkSpecializationInfo si{};
  si.mapEntryCount = static_cast<uint32_t>(entries.size());
  si.pMapEntries = entries.data();
  si.dataSize = spec.constants.size() * 4;
  si.pData = spec.constants.data();

  VkComputePipelineCreateInfo cpci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  cpci.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
  cpci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  cpci.stage.module = k->module_;
  cpci.stage.pName = "main";
  cpci.stage.pSpecializationInfo = spec.constants.empty() ? nullptr : &si;
  cpci.layout = k->layout_;
  POMONA_VK(vkCreateComputePipelines(dev, ctx->pipeline_cache(), 1, &cpci, nullptr, &k->pipeline_),
            spec.shader + ": vkCreateComputePipelines");
  return k;
}

Kernel::~Kernel() {
  if (!ctx_ || ctx_->native()) return;
  VkDevice dev = ctx_->device();
  if (pipeline_) vkDestroyPipeline(dev, pipeline_, nullptr);
  if (layout_) vkDestroyPipelineLayout(dev, layout_, nullptr);
  if (set_layout_) vkDestroyDescriptorSetLayout(dev, set_layout_, nullptr);
  if (module_) vkDestroyShaderModule(dev, module_, nullptr);
}

}  // namespace pomona
