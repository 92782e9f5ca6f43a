// Pipelines with one push-descriptor set each (no descriptor pools), built from embedded SPIR-V.
#pragma once

#include "vk/context.h"

#include <map>
#include <memory>
#include <mutex>
#include <span>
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

// Every field goes into PipelineCache::graphics's key: a new field must be added there too.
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
  uint32_t colorAttachments = 1;  // that many colour attachments, each of colorFormat with `blend`
  VkFormat depthFormat = VK_FORMAT_UNDEFINED;
  bool depthTest = false;
  bool depthWrite = false;
  bool depthClamp = false;  // primitives are not clipped at near and far, their depth clamped (needs the feature)
  VkCompareOp depthCompare = VK_COMPARE_OP_GREATER_OR_EQUAL;  // reversed Z
  Blend blend = Blend::None;
  std::vector<uint32_t> fragmentConstants;  // specialization constants 0, 1, ... of the fragment shader
};

Pipeline makeGraphicsPipeline(Context& ctx, const GraphicsPipelineDesc& desc);

// Pipelines built once per distinct description and shared: the volumes of a scene draw with the same
// few (lavapipe compiles every pipeline to machine code, megabytes and milliseconds apiece). Owned by
// the Context (ctx.pipelines()); the references stay valid until it is destroyed.
class PipelineCache {
 public:
  explicit PipelineCache(Context& ctx) : ctx_(ctx) {}
  const Pipeline& compute(const std::string& shader, const BindingTypes& bindings, uint32_t pushConstantBytes,
                          const std::vector<uint32_t>& constants = {});
  const Pipeline& graphics(const GraphicsPipelineDesc& desc);
  size_t size() const { return pipelines_.size(); }

 private:
  Context& ctx_;
  std::mutex mutex_;
  std::map<std::string, std::unique_ptr<Pipeline>> pipelines_;  // by a serialisation of the description
};

// One descriptor of a push-descriptor write: a buffer range or an image; a default-constructed one
// (type VK_DESCRIPTOR_TYPE_MAX_ENUM) writes nothing: a binding of the layout this pass's shader does not use.
struct Descriptor {
  VkDescriptorType type = VK_DESCRIPTOR_TYPE_MAX_ENUM;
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
void bindPipeline(Context& ctx, VkCommandBuffer cmd, const Pipeline& p, std::span<const Descriptor> descriptors,
                  const void* pushConstants = nullptr, uint32_t pushBytes = 0);
inline void bindPipeline(Context& ctx, VkCommandBuffer cmd, const Pipeline& p, const std::vector<Descriptor>& descriptors,
                         const void* pushConstants = nullptr, uint32_t pushBytes = 0) {
  bindPipeline(ctx, cmd, p, std::span<const Descriptor>(descriptors), pushConstants, pushBytes);
}

}  // namespace nebel::vk
