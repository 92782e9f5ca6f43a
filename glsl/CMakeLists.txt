# Every shader in glsl/, compiled at build time and embedded in nebel_shaders.
set(NEBEL_SORT_SHADERS)
include(${CMAKE_CURRENT_SOURCE_DIR}/sort_shaders.cmake OPTIONAL)  # sets NEBEL_SORT_SHADERS
nebel_add_shader_library(nebel_shaders SOURCES
  fullscreen.vert
  sky.frag
  opaque.vert
  opaque.frag
  ground.frag
  terrain.frag
  fog.vert
  fog_pcp.vert
  fog_pcp.frag
  fog_mip.frag
  fog_depth.frag
  fog_resolve.frag
  preint_table.comp
  radiance.comp
  volume_cull.comp
  volume_args.comp
  volume_classify.comp
  volume.vert
  volume_preint.frag
  volume_exact.frag
  volume_pcp.frag
  volume_classify_cells.comp
  volume_cells.vert
  volume_cells_preint.frag
  volume_cells_exact.frag
  volume_cells_pcp.frag
  present.vert
  present.frag
  ${NEBEL_SORT_SHADERS}
)
