# libFuzzer targets (docs/fuzzing.md). Only with -DNEBEL_FUZZ=ON and clang; run them with tools/fuzz,
# which also compiles the libraries with -fsanitize=fuzzer-no-link,address,undefined for coverage.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "NEBEL_FUZZ needs clang (CC=clang CXX=clang++); use tools/fuzz")
endif()

set(NEBEL_FUZZ_SANITIZERS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fsanitize-recover=alignment
                          -fno-omit-frame-pointer)

# nebel_add_fuzzer(name libs...): tests/fuzz/<name>.cpp -> build-fuzz/tests/fuzz/<name>
function(nebel_add_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_compile_options(${name} PRIVATE ${NEBEL_FUZZ_SANITIZERS} -g)
  target_link_options(${name} PRIVATE ${NEBEL_FUZZ_SANITIZERS})
  list(APPEND NEBEL_FUZZERS ${name})
  set(NEBEL_FUZZERS ${NEBEL_FUZZERS} PARENT_SCOPE)
endfunction()

nebel_add_fuzzer(fuzz_scene nebel_core)
nebel_add_fuzzer(fuzz_series nebel_core)
nebel_add_fuzzer(fuzz_image nebel_core)
nebel_add_fuzzer(fuzz_heightmap nebel_terrain nebel_core)
nebel_add_fuzzer(fuzz_pvm nebel_volume nebel_core)
nebel_add_fuzzer(fuzz_vdb nebel_volume nebel_core)

add_custom_target(fuzzers DEPENDS ${NEBEL_FUZZERS})
