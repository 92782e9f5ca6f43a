# The Python module `nebel` (pybind11): build/python/nebel.cpython-*.so, imported with
# PYTHONPATH=build/python (README, docs/python.md).
pybind11_add_module(nebel_python MODULE module.cpp)
set_target_properties(nebel_python PROPERTIES OUTPUT_NAME nebel LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
target_link_libraries(nebel_python PRIVATE nebel_commands)
