cmake_minimum_required(VERSION 3.25)
project(subcull LANGUAGES CXX VERSION 0.1.0)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SUBCULL_BUILD_TESTS "Build the GoogleTest suite" ON)
# Where the shared third-party scenes live (tests skip what is missing).
set(SUBCULL_SHARED_SCENES "${CMAKE_CURRENT_SOURCE_DIR}/../shared/scenes" CACHE PATH
    "Folder of the shared test scenes")

find_package(Threads REQUIRED)
find_package(glm CONFIG REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED)
find_package(tinyobjloader CONFIG REQUIRED)
find_package(OpenEXR 3.1 CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(glfw3 3.3 CONFIG REQUIRED)  # the viewer's window
find_library(STB_LIBRARY stb REQUIRED)  # Debian's libstb (stb_image_write for PNG)
find_path(STB_INCLUDE_DIR stb_image_write.h PATH_SUFFIXES stb REQUIRED)
include(cmake/shaders.cmake)  # Vulkan, glslc; subcull_shaders: the embedded SPIR-V

# Warnings as errors for our code only.
# -Wno-restrict: GCC 12 reports false positives inside std::string at -O3 (GCC bug 105651).
set(SUBCULL_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Wno-restrict -Werror)
if(CMAKE_CXX_FLAGS MATCHES "-fsanitize")
  # The sanitizers' instrumentation makes GCC 12 report maybe-uninitialized inside the
  # standard library (std::function in std::regex); keep it a warning there.
  list(APPEND SUBCULL_WARNINGS -Wno-error=maybe-uninitialized)
endif()

# The C++ twins of the kernels (traversal, masks' float lanes, the integrator) round
# as the GPU code does only if no multiply and add are fused behind their back: GCC
# fuses by default wherever the target has FMA (say, with -march=native).
add_compile_options(-ffp-contract=off)

# host/: the library, one static library per stage (host/<stage>/*.cpp), in data-flow
# order; each stage links the stages it reads from. subcull_host is all of them.
set(SUBCULL_STAGES common scene bvh trace cull gpu io render stats view bench)
set(SUBCULL_DEPS_scene subcull_common TinyGLTF::TinyGLTF tinyobjloader::tinyobjloader nlohmann_json::nlohmann_json)
set(SUBCULL_DEPS_bvh subcull_scene)
set(SUBCULL_DEPS_trace subcull_bvh)
set(SUBCULL_DEPS_cull subcull_trace)
set(SUBCULL_DEPS_gpu subcull_cull Vulkan::Vulkan subcull_shaders)
set(SUBCULL_DEPS_io subcull_trace OpenEXR::OpenEXR nlohmann_json::nlohmann_json ${STB_LIBRARY})
set(SUBCULL_DEPS_render subcull_cull subcull_io subcull_gpu)
set(SUBCULL_DEPS_stats subcull_render)
set(SUBCULL_DEPS_view subcull_render glfw)
# The bench's optional peer: Intel Embree 3 (Debian libembree-dev).
find_package(embree 3.13 CONFIG QUIET)
set(SUBCULL_DEPS_bench subcull_stats)
if(embree_FOUND)
  list(APPEND SUBCULL_DEPS_bench embree)
endif()
add_library(subcull_host INTERFACE)
foreach(stage IN LISTS SUBCULL_STAGES)
  file(GLOB sources CONFIGURE_DEPENDS host/${stage}/*.cpp)
  if(sources)
    add_library(subcull_${stage} STATIC ${sources})
    target_compile_options(subcull_${stage} PRIVATE ${SUBCULL_WARNINGS})
    set(scope PUBLIC)
  else()
    add_library(subcull_${stage} INTERFACE)
    set(scope INTERFACE)
  endif()
  target_include_directories(subcull_${stage} ${scope} host shaders/shared)
  target_compile_definitions(subcull_${stage} ${scope} GLM_FORCE_XYZW_ONLY GLM_ENABLE_EXPERIMENTAL)
  target_link_libraries(subcull_${stage} ${scope} glm::glm Threads::Threads ${SUBCULL_DEPS_${stage}})
  target_link_libraries(subcull_host INTERFACE subcull_${stage})
endforeach()
target_include_directories(subcull_io PRIVATE ${STB_INCLUDE_DIR})
target_include_directories(subcull_view PRIVATE ${STB_INCLUDE_DIR})
target_compile_definitions(subcull_bench PRIVATE SUBCULL_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
                           $<$<BOOL:${embree_FOUND}>:SUBCULL_HAVE_EMBREE>)
# default_manifest_path(): scenes/manifest.json of this source tree.
target_compile_definitions(subcull_scene PRIVATE SUBCULL_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

# app/: the subcull executable.
file(GLOB SUBCULL_APP_SOURCES CONFIGURE_DEPENDS app/*.cpp)
add_executable(subcull ${SUBCULL_APP_SOURCES})
target_compile_options(subcull PRIVATE ${SUBCULL_WARNINGS})
target_link_libraries(subcull PRIVATE subcull_host)
target_compile_definitions(subcull PRIVATE SUBCULL_VERSION="${PROJECT_VERSION}")

if(SUBCULL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
