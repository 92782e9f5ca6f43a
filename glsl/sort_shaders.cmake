# The GPU radix sort's shaders (src/render/radix_sort.cpp); included by glsl/CMakeLists.txt.
set(NEBEL_SORT_SHADERS
  radix_args.comp
  radix_histogram.comp
  radix_scan.comp
  radix_scatter.comp
  radix_copy.comp
)
