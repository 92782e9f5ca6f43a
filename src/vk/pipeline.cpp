// Pipeline creation from the embedded SPIR-V (see cmake/Shaders.cmake).
#include "vk/pipeline.h"

#include "core/error.h"

#include <span>

namespace nebel {
std::span<const uint32_t> shaderCode(const std::string& name);  // generated: glsl/ -> SPIR-V
}

namespace nebel::vk {
namespace {

VkShaderModule makeModule(Context& ctx, const std::string& name) {
  std::span<const uint32_t> code = shaderCode(name);
  VkShaderModuleCreateInfo ci{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  ci.codeSize = code.size() * sizeof(uint32_t);
  ci.pCode = code.data();
  VkShaderModule m;
  VK_CHECK(vkCreateShaderModule(ctx.device, &ci, nullptr, &m));
  return m;
}

void makeLayout(Context& ctx, const BindingTypes& bindings, uint32_t pushBytes, VkShaderStageFlags stages,
                VkDescriptorSetLayout& setLayout, VkPipelineLayout& layout) {
  std::vector<VkDescriptorSetLayoutBinding> b;
  for (uint32_t i = 0; i < bindings.size(); ++i) b.push_back({i, bindings[i], 1, stages, nullptr});
  VkDescriptorSetLayoutCreateInfo si{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  si.flags = VK_DESCRIPTOR_SET_LAYOUT_CREATE_PUSH_DESCRIPTOR_BIT_KHR;
  si.bindingCount = uint32_t(b.size());
  si.pBindings = b.data();
  VK_CHECK(vkCreateDescriptorSetLayout(ctx.device, &si, nullptr, &setLayout));
  VkPushConstantRange range{stages, 0, pushBytes};
  VkPipelineLayoutCreateInfo li{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  li.setLayoutCount = 1;
  li.pSetLayouts = &setLayout;
  li.pushConstantRangeCount = pushBytes ? 1 : 0;
  li.pPushConstantRanges = &range;
  VK_CHECK(vkCreatePipelineLayout(ctx.device, &li, nullptr, &layout));
}

}  // namespace

Pipeline& Pipeline::operator=(Pipeline&& o) noexcept {
  if (this != &o) {
    reset();
    std::swap(ctx_, o.ctx_);
    std::swap(pipeline_, o.pipeline_);
    std::swap(layout_, o.layout_);
    std::swap(setLayout_, o.setLayout_);
    std::swap(bindPoint_, o.bindPoint_);
  }
  return *this;
}

void Pipeline::reset() {
  if (!ctx_) return;
  if (pipeline_) vkDestroyPipeline(ctx_->device, pipeline_, nullptr);
  if (layout_) vkDestroyPipelineLayout(ctx_->device, layout_, nullptr);
  if (setLayout_) vkDestroyDescriptorSetLayout(ctx_->device, setLayout_, nullptr);
  pipeline_ = VK_NULL_HANDLE;
  layout_ = VK_NULL_HANDLE;
  setLayout_ = VK_NULL_HANDLE;
  ctx_ = nullptr;
}

Pipeline makeComputePipeline(Context& ctx, const std::string& shader, const BindingTypes& bindings, uint32_t pushBytes,
                             const std::vector<uint32_t>& constants) {
  VkDescriptorSetLayout setLayout;
  VkPipelineLayout layout;
  makeLayout(ctx, bindings, pushBytes, VK_SHADER_STAGE_COMPUTE_BIT, setLayout, layout);
  VkShaderModule module = makeModule(ctx, shader);
  std::vector<VkSpecializationMapEntry> entries;
  for (uint32_t i = 0; i < constants.size(); ++i) entries.push_back({i, i * 4, 4});
  VkSpecializationInfo spec{uint32_t(entries.size()), entries.data(), constants.size() * 4, constants.data()};
  VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  ci.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, nullptr, 0, VK_SHADER_STAGE_COMPUTE_BIT, module, "main",
              entries.empty() ? nullptr : &spec};
  ci.layout = layout;
  VkPipeline pipeline;
  VkResult r = vkCreateComputePipelines(ctx.device, VK_NULL_HANDLE, 1, &ci, nullptr, &pipeline);
  vkDestroyShaderModule(ctx.device, module, nullptr);
  VK_CHECK(r);
  return Pipeline(ctx, pipeline, layout, setLayout, VK_PIPELINE_BIND_POINT_COMPUTE);
}

Pipeline makeGraphicsPipeline(Context& ctx, const GraphicsPipelineDesc& d) {
  VkDescriptorSetLayout setLayout;
  VkPipelineLayout layout;
  makeLayout(ctx, d.bindings, d.pushConstantBytes, VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, setLayout, layout);
  VkShaderModule vs = makeModule(ctx, d.vertexShader);
  VkShaderModule fs = makeModule(ctx, d.fragmentShader);
  std::vector<VkSpecializationMapEntry> entries;
  for (uint32_t i = 0; i < d.fragmentConstants.size(); ++i) entries.push_back({i, i * 4, 4});
  VkSpecializationInfo spec{uint32_t(entries.size()), entries.data(), d.fragmentConstants.size() * 4, d.fragmentConstants.data()};
  VkPipelineShaderStageCreateInfo stages[2] = {
      {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, nullptr, 0, VK_SHADER_STAGE_VERTEX_BIT, vs, "main", nullptr},
      {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, nullptr, 0, VK_SHADER_STAGE_FRAGMENT_BIT, fs, "main",
       entries.empty() ? nullptr : &spec}};
  VkPipelineVertexInputStateCreateInfo vi{VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO};
  vi.vertexBindingDescriptionCount = uint32_t(d.vertexBindings.size());
  vi.pVertexBindingDescriptions = d.vertexBindings.data();
  vi.vertexAttributeDescriptionCount = uint32_t(d.vertexAttributes.size());
  vi.pVertexAttributeDescriptions = d.vertexAttributes.data();
  VkPipelineInputAssemblyStateCreateInfo ia{VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO};
  ia.topology = d.topology;
  VkPipelineViewportStateCreateInfo vp{VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO};
  vp.viewportCount = 1;
  vp.scissorCount = 1;
  VkPipelineRasterizationStateCreateInfo rs{VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO};
  rs.polygonMode = VK_POLYGON_MODE_FILL;
  rs.depthClampEnable = d.depthClamp;
  rs.cullMode = d.cullMode;
  rs.frontFace = VK_FRONT_FACE_COUNTER_CLOCKWISE;
  rs.lineWidth = 1.0f;
  VkPipelineMultisampleStateCreateInfo ms{VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO};
  ms.rasterizationSamples = VK_SAMPLE_COUNT_1_BIT;
  VkPipelineDepthStencilStateCreateInfo ds{VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO};
  ds.depthTestEnable = d.depthTest;
  ds.depthWriteEnable = d.depthWrite;
  ds.depthCompareOp = d.depthCompare;
  VkPipelineColorBlendAttachmentState att{};
  att.colorWriteMask = VK_COLOR_COMPONENT_R_BIT | VK_COLOR_COMPONENT_G_BIT | VK_COLOR_COMPONENT_B_BIT | VK_COLOR_COMPONENT_A_BIT;
  if (d.blend == Blend::Premultiplied) {
    att.blendEnable = VK_TRUE;
    att.srcColorBlendFactor = VK_BLEND_FACTOR_ONE;
    att.dstColorBlendFactor = VK_BLEND_FACTOR_ONE_MINUS_SRC_ALPHA;
    att.colorBlendOp = VK_BLEND_OP_ADD;
    att.srcAlphaBlendFactor = VK_BLEND_FACTOR_ONE;
    att.dstAlphaBlendFactor = VK_BLEND_FACTOR_ONE_MINUS_SRC_ALPHA;
    att.alphaBlendOp = VK_BLEND_OP_ADD;
  } else if (d.blend == Blend::Additive || d.blend == Blend::AdditiveAll || d.blend == Blend::Max) {
    att.blendEnable = VK_TRUE;
    att.srcColorBlendFactor = VK_BLEND_FACTOR_ONE;
    att.dstColorBlendFactor = VK_BLEND_FACTOR_ONE;
    att.colorBlendOp = d.blend == Blend::Max ? VK_BLEND_OP_MAX : VK_BLEND_OP_ADD;
    att.srcAlphaBlendFactor = d.blend == Blend::AdditiveAll ? VK_BLEND_FACTOR_ONE : VK_BLEND_FACTOR_ZERO;
    att.dstAlphaBlendFactor = VK_BLEND_FACTOR_ONE;
    att.alphaBlendOp = VK_BLEND_OP_ADD;
  }
  const std::vector<VkPipelineColorBlendAttachmentState> atts(d.colorAttachments, att);
  const std::vector<VkFormat> formats(d.colorAttachments, d.colorFormat);
  VkPipelineColorBlendStateCreateInfo cb{VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO};
  cb.attachmentCount = d.colorAttachments;
  cb.pAttachments = atts.data();
  VkDynamicState dyn[] = {VK_DYNAMIC_STATE_VIEWPORT, VK_DYNAMIC_STATE_SCISSOR};
  VkPipelineDynamicStateCreateInfo dy{VK_STRUCTURE_TYPE_PIPELINE_DYNAMIC_STATE_CREATE_INFO};
  dy.dynamicStateCount = 2;
  dy.pDynamicStates = dyn;
  VkPipelineRenderingCreateInfo ri{VK_STRUCTURE_TYPE_PIPELINE_RENDERING_CREATE_INFO};
  ri.colorAttachmentCount = d.colorAttachments;
  ri.pColorAttachmentFormats = formats.data();
  ri.depthAttachmentFormat = d.depthFormat;
  VkGraphicsPipelineCreateInfo ci{VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO, &ri};
  ci.stageCount = 2;
  ci.pStages = stages;
  ci.pVertexInputState = &vi;
  ci.pInputAssemblyState = &ia;
  ci.pViewportState = &vp;
  ci.pRasterizationState = &rs;
  ci.pMultisampleState = &ms;
  ci.pDepthStencilState = &ds;
  ci.pColorBlendState = &cb;
  ci.pDynamicState = &dy;
  ci.layout = layout;
  VkPipeline pipeline;
  VkResult r = vkCreateGraphicsPipelines(ctx.device, VK_NULL_HANDLE, 1, &ci, nullptr, &pipeline);
  vkDestroyShaderModule(ctx.device, vs, nullptr);
  vkDestroyShaderModule(ctx.device, fs, nullptr);
  VK_CHECK(r);
  return Pipeline(ctx, pipeline, layout, setLayout, VK_PIPELINE_BIND_POINT_GRAPHICS);
}

void bindPipeline(Context& ctx, VkCommandBuffer cmd, const Pipeline& p, std::span<const Descriptor> descriptors,
                  const void* pushConstants, uint32_t pushBytes) {
  vkCmdBindPipeline(cmd, p.bindPoint(), p.handle());
  std::vector<VkWriteDescriptorSet> writes;
  writes.reserve(descriptors.size());
  for (uint32_t i = 0; i < descriptors.size(); ++i) {
    const Descriptor& d = descriptors[i];
    if (d.type == VK_DESCRIPTOR_TYPE_MAX_ENUM) continue;
    VkWriteDescriptorSet w{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    w.dstBinding = i;
    w.descriptorCount = 1;
    w.descriptorType = d.type;
    if (d.type == VK_DESCRIPTOR_TYPE_STORAGE_BUFFER || d.type == VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER) w.pBufferInfo = &d.buffer;
    else w.pImageInfo = &d.image;
    writes.push_back(w);
  }
  if (!writes.empty()) ctx.cmdPushDescriptorSet(cmd, p.bindPoint(), p.layout(), 0, uint32_t(writes.size()), writes.data());
  if (pushBytes)
    vkCmdPushConstants(cmd, p.layout(), p.bindPoint() == VK_PIPELINE_BIND_POINT_COMPUTE
                                            ? VK_SHADER_STAGE_COMPUTE_BIT
                                            : VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT,
                       0, pushBytes, pushConstants);
}

namespace {
void appendKey(std::string& key, uint64_t v) {
  key += std::to_string(v);
  key += ',';
}
}  // namespace

const Pipeline& PipelineCache::compute(const std::string& shader, const BindingTypes& bindings, uint32_t pushBytes,
                                       const std::vector<uint32_t>& constants) {
  std::string key = "compute:" + shader + ":";
  for (VkDescriptorType t : bindings) appendKey(key, t);
  appendKey(key, pushBytes);
  for (uint32_t c : constants) appendKey(key, c);
  std::lock_guard<std::mutex> lock(mutex_);
  std::unique_ptr<Pipeline>& p = pipelines_[key];
  if (!p) p = std::make_unique<Pipeline>(makeComputePipeline(ctx_, shader, bindings, pushBytes, constants));
  return *p;
}

const Pipeline& PipelineCache::graphics(const GraphicsPipelineDesc& d) {
  std::string key = "graphics:" + d.vertexShader + ":" + d.fragmentShader + ":";
  for (VkDescriptorType t : d.bindings) appendKey(key, t);
  appendKey(key, d.pushConstantBytes);
  for (const VkVertexInputBindingDescription& b : d.vertexBindings) {
    appendKey(key, b.binding);
    appendKey(key, b.stride);
    appendKey(key, b.inputRate);
  }
  for (const VkVertexInputAttributeDescription& a : d.vertexAttributes) {
    appendKey(key, a.location);
    appendKey(key, a.binding);
    appendKey(key, a.format);
    appendKey(key, a.offset);
  }
  for (uint64_t v : {uint64_t(d.topology), uint64_t(d.cullMode), uint64_t(d.colorFormat), uint64_t(d.colorAttachments), uint64_t(d.depthFormat),
                     uint64_t(d.depthTest), uint64_t(d.depthWrite), uint64_t(d.depthClamp), uint64_t(d.depthCompare),
                     uint64_t(d.blend)})
    appendKey(key, v);
  for (uint32_t c : d.fragmentConstants) appendKey(key, c);
  std::lock_guard<std::mutex> lock(mutex_);
  std::unique_ptr<Pipeline>& p = pipelines_[key];
  if (!p) p = std::make_unique<Pipeline>(makeGraphicsPipeline(ctx_, d));
  return *p;
}

}  // namespace nebel::vk
