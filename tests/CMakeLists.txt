# One GoogleTest executable per stage (tests/<stage>/*.cpp), so a stage's tests build
# and run on their own: `ninja subcull_tests_bvh && ctest -R bvh`.
find_package(GTest CONFIG REQUIRED)
include(GoogleTest)

foreach(stage IN ITEMS common scene bvh trace cull gpu io render stats view bench app)
  file(GLOB sources CONFIGURE_DEPENDS ${stage}/*.cpp)
  if(NOT sources)
    continue()
  endif()
  add_executable(subcull_tests_${stage} ${sources})
  target_compile_options(subcull_tests_${stage} PRIVATE ${SUBCULL_WARNINGS})
  target_include_directories(subcull_tests_${stage} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(subcull_tests_${stage} PRIVATE subcull_host GTest::gtest_main)
  target_compile_definitions(subcull_tests_${stage} PRIVATE
    SUBCULL_SHARED_SCENES="${SUBCULL_SHARED_SCENES}"
    SUBCULL_APP_PATH="$<TARGET_FILE:subcull>"
    SUBCULL_VERSION="${PROJECT_VERSION}")
  add_dependencies(subcull_tests_${stage} subcull)
  gtest_discover_tests(subcull_tests_${stage} TEST_PREFIX "${stage}." DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 900)
endforeach()

# The viewer's input test sends X11 events to its window.
find_package(X11 REQUIRED)
target_link_libraries(subcull_tests_view PRIVATE X11::X11)

# GPU vs CPU throughput benchmark (prints a table; not a test).
add_executable(subcull_gpu_bench gpu/bench/gpu_trace_bench.cpp)
target_compile_options(subcull_gpu_bench PRIVATE ${SUBCULL_WARNINGS})
target_include_directories(subcull_gpu_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/gpu)
target_link_libraries(subcull_gpu_bench PRIVATE subcull_host)

# Mask build CPU time against the BVH build (prints a table; not a test).
add_executable(subcull_mask_bench cull/bench/mask_bench.cpp)
target_compile_options(subcull_mask_bench PRIVATE ${SUBCULL_WARNINGS})
target_link_libraries(subcull_mask_bench PRIVATE subcull_host)

# Buffer-address loads against texel fetches (prints a table; not a test).
add_executable(subcull_load_bench gpu/bench/load_bench.cpp)
target_compile_options(subcull_load_bench PRIVATE ${SUBCULL_WARNINGS})
target_link_libraries(subcull_load_bench PRIVATE subcull_host)
