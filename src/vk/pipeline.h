// Pipelines with one push-descriptor set each (no descriptor pools), built from embedded SPIR-V.
#pragma once

#include "vk/context.h"

#include <string>
#include <utility>
#include <vector>

namespace nebel::vk {

class Pipeline {
 public:
  Pipeline() = default;
  Pipeline(Context& ctx, VkPipeline pipeline, VkPipelineLayout layout, VkDescriptorSetLayout setLayout, VkPipelineBindPoint bindPoint)
      : ctx_(&ctx), pipeline_(pipeline), layout_(layout), setLayout_(setLayout), bindPoint_(bindPoint) {}
  ~Pipeline() { reset(); }
  Pipeline(Pipeline&& o) noexcept { *this = std::move(o); }
  Pipeline& operator=(Pipeline&& o) noexcept;
  void reset();

  VkPipeline handle() const { return pipeline_; }
  VkPipelineLayout layout() const { return layout_; }
  VkPipelineBindPoint bindPoint() const { return bindPoint_; }
  explicit operator bool() const { return pipeline_ != VK_NULL_HANDLE; }

 private:
  Context* ctx_ = nullptr;
  VkPipeline pipeline_ = VK_NULL_HANDLE;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  VkDescriptorSetLayout setLayout_ = VK_NULL_HANDLE;
  VkPipelineBindPoint bindPoint_ = VK_PIPELINE_BIND_POINT_COMPUTE;
};

// Descriptor types of bindings 0, 1, ... of the pipeline's single push-descriptor set.
using BindingTypes = std::vector<VkDescriptorType>;

// `constants`: specialization constants 0, 1, ... of the shader (uint32 each).
Pipeline makeComputePipeline(Context& ctx, const std::string& shader, const BindingTypes& bindings, uint32_t pushConstantBytes,
                             const std::vector<uint32_t>& constants = {});

enum class Blend {
  None,           // opaque
  Premultiplied,  // C = Cs + (1 - As) Cd, A = As + (1 - As) Ad: back-to-front compositing
  Additive,       // C = Cs + Cd, A unchanged: emission-only (PCP)
  AdditiveAll,    // every channel summed (accumulation targets)
  Max,            // C = max(Cs, Cd), A unchanged: maximum intensity
};

struct GraphicsPipelineDesc {
  std::string vertexShader;
  std::string fragmentShader;
  BindingTypes bindings;
  uint32_t pushConstantBytes = 0;
  std::vector<VkVertexInputBindingDescription> vertexBindings;
  std::vector<VkVertexInputAttributeDescription> vertexAttributes;
  VkPrimitiveTopology topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST;
  VkCullModeFlags cullMode = VK_CULL_MODE_NONE;
  VkFormat colorFormat = VK_FORMAT_R32G32B32A32_SFLOAT;
  VkFormat depthFormat = VK_FORMAT_UNDEFINED;
  bool depthTest = false;
  bool depthWrite = false;
  bool depthClamp = false;  // primitives are not clipped at near and far, their depth clamped (needs the feature)
  VkCompareOp depthCompare = VK_COMPARE_OP_GREATER_OR_EQUAL;  // reversed Z
  Blend blend = Blend::None;
  std::vector<uint32_t> fragmentConstants;  // specialization constants 0, 1, ... of the fragment shader
};

Pipeline makeGraphicsPipeline(Context& ctx, const GraphicsPipelineDesc& desc);

// One descriptor of a push-descriptor write: a buffer range or an image.
struct Descriptor {
  VkDescriptorType type;
  VkDescriptorBufferInfo buffer{};
  VkDescriptorImageInfo image{};
  static Descriptor storageBuffer(VkBuffer b, VkDeviceSize offset = 0, VkDeviceSize range = VK_WHOLE_SIZE) {
    return {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, {b, offset, range}, {}};
  }
  static Descriptor uniformBuffer(VkBuffer b, VkDeviceSize offset = 0, VkDeviceSize range = VK_WHOLE_SIZE) {
    return {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, {b, offset, range}, {}};
  }
  static Descriptor storageImage(VkImageView v) { return {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, {}, {VK_NULL_HANDLE, v, VK_IMAGE_LAYOUT_GENERAL}}; }
  static Descriptor sampledImage(VkSampler s, VkImageView v, VkImageLayout layout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL) {
    return {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, {}, {s, v, layout}};
  }
};

// Binds the pipeline and pushes its descriptors (binding i = descriptors[i]) and push constants.
void bindPipeline(Context& ctx, VkCommandBuffer cmd, const Pipeline& p, const std::vector<Descriptor>& descriptors,
                  const void* pushConstants = nullptr, uint32_t pushBytes = 0);

}  // namespace nebel::vk
