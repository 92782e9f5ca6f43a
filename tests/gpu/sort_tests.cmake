# The GPU radix sort's tests (src/render/radix_sort.h); included by tests/gpu/CMakeLists.txt.
nebel_add_test(NAME test_sort LABEL gpu SOURCES test_radix_sort.cpp LIBS nebel_gputest)
# Same source, 10 M keys only.
nebel_add_test(NAME test_sort_slow LABEL slow SOURCES test_radix_sort.cpp LIBS nebel_gputest)
if(TARGET test_sort_slow)
  target_compile_definitions(test_sort_slow PRIVATE NEBEL_SORT_SLOW=1)
endif()
