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
  # Volumes: the lattice source's passes; the other sources (glsl/shared.h NEBEL_SOURCE_*) are
  # variants of the same files; a method is one fragment shader compiled once per source.
  volume_cull.comp
  volume_args.comp
  volume_classify.comp
  volume_classify_lod.comp=volume_classify.comp:NEBEL_TET_SOURCE=1
  volume_classify_explicit.comp=volume_classify.comp:NEBEL_TET_SOURCE=2
  volume.vert
  volume_preint.frag
  volume_exact.frag
  volume_pcp.frag
  volume_preint_lod.frag=volume_preint.frag:NEBEL_TET_SOURCE=1
  volume_exact_lod.frag=volume_exact.frag:NEBEL_TET_SOURCE=1
  volume_pcp_lod.frag=volume_pcp.frag:NEBEL_TET_SOURCE=1
  volume_preint_explicit.frag=volume_preint.frag:NEBEL_TET_SOURCE=2
  volume_classify_cells.comp
  volume_cells.vert
  volume_cells_preint.frag
  volume_cells_exact.frag
  volume_cells_pcp.frag
  present.vert
  present.frag
  ${NEBEL_SORT_SHADERS}
)
