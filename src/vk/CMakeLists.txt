# The thin Vulkan layer: context, resources, pipelines (RAII owners that expose raw handles).
add_library(nebel_vk STATIC
  context.cpp
  resources.cpp
  pipeline.cpp
  swapchain.cpp
  submit.cpp
)
# Pipelines are built from the embedded SPIR-V (glsl/: nebel::shaderCode).
target_link_libraries(nebel_vk PUBLIC nebel_core Vulkan::Vulkan PRIVATE nebel_shaders)
