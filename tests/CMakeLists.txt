# Test tiers (labels): unit = CPU only, no device; gpu = a compute pass against its CPU twin on
# lavapipe; pixel = whole images against the CPU reference or a closed form; slow = long ones.
# `ctest -L unit` runs without any Vulkan device.
find_package(GTest REQUIRED)
include(GoogleTest)

set(NEBEL_SHARED_DATA ${CMAKE_SOURCE_DIR}/../shared/data CACHE PATH "Outside test data (../shared/data)")

# nebel_add_test(NAME name LABEL label SOURCES ... LIBS ...)
function(nebel_add_test)
  cmake_parse_arguments(ARG "" "NAME;LABEL" "SOURCES;LIBS" ${ARGN})
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${ARG_NAME} PRIVATE
    NEBEL_SHARED_DATA="${NEBEL_SHARED_DATA}" NEBEL_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    NEBEL_BINARY="$<TARGET_FILE:nebel>")
  gtest_discover_tests(${ARG_NAME} PROPERTIES LABELS ${ARG_LABEL} DISCOVERY_TIMEOUT 60)
endfunction()

add_subdirectory(core)
add_subdirectory(volume)
add_subdirectory(optics)
add_subdirectory(terrain)
add_subdirectory(viewer)
add_subdirectory(gpu)
add_subdirectory(cli)

# The Python module (step 14): pytest on build/python, with the validation layer.
if(NEBEL_PYTHON)
  add_test(NAME Python.Module COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_SOURCE_DIR}/tests/python)
  set_tests_properties(Python.Module PROPERTIES LABELS pixel ENVIRONMENT
    "PYTHONPATH=${CMAKE_BINARY_DIR}/python;NEBEL_VALIDATION=1;XDG_RUNTIME_DIR=/tmp;NEBEL_BINARY=$<TARGET_FILE:nebel>;NEBEL_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
endif()
