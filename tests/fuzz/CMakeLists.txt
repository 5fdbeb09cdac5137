# libFuzzer targets for the mesh and JSON readers. A project of its own, configured by
# scripts/fuzz.sh (not part of the main build; needs clang):
#   cmake -S tests/fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ && cmake --build build-fuzz
# The readers' common/*.cpp (and what they use) are compiled here with coverage instrumentation
# and ASan + UBSan.
cmake_minimum_required(VERSION 3.16)
project(xparam_fuzz LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzz targets need clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()

get_filename_component(XPARAM_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.2 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenMesh REQUIRED)
find_package(Threads REQUIRED)
find_path(STB_INCLUDE_DIR stb_image_write.h PATH_SUFFIXES stb REQUIRED)

set(XPARAM_VERSION "fuzz")
configure_file(${XPARAM_ROOT}/common/version.h.in ${CMAKE_BINARY_DIR}/generated/common/version.h
               @ONLY)

set(SAN -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
add_compile_options(-Wall -Wextra -g)

# Only what the readers (and make_seeds.cpp) need: the rest of common/ is not read-side code.
set(XPARAM_COMMON_SOURCES)
foreach(_m aabb_tree atomic_write barycentric embedding_io fast_json_parse json_io load_mesh log
           map_io mesh mesh_io partmap_io parts sha256 skeleton skeleton_match smoothed_io
           synthetic_shapes)
  list(APPEND XPARAM_COMMON_SOURCES ${XPARAM_ROOT}/common/${_m}.cpp)
endforeach()
add_library(xparam_common_fuzz STATIC ${XPARAM_COMMON_SOURCES})
target_include_directories(xparam_common_fuzz PUBLIC ${XPARAM_ROOT} ${CMAKE_BINARY_DIR}/generated
                                                     ${STB_INCLUDE_DIR})
target_link_libraries(xparam_common_fuzz PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
                                                CLI11::CLI11 OpenMeshCore Threads::Threads)
target_compile_definitions(xparam_common_fuzz PUBLIC _USE_MATH_DEFINES)
target_compile_options(xparam_common_fuzz PUBLIC ${SAN} -fsanitize=fuzzer-no-link)
target_link_options(xparam_common_fuzz PUBLIC ${SAN})

# The entry points, compiled once.
add_library(xparam_fuzz_runner STATIC ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_runner.cpp)
target_link_libraries(xparam_fuzz_runner PUBLIC xparam_common_fuzz)
target_compile_definitions(xparam_fuzz_runner PRIVATE
                           XPARAM_FUZZ_CONTEXT_DIR="${CMAKE_CURRENT_SOURCE_DIR}/context")

# One executable per target: fuzz_<target>.
set(XPARAM_FUZZ_TARGETS mesh_off mesh_obj mesh_ply mesh_stl json_skeleton json_parts json_match
                        json_embedding json_partmap json_smoothed json_map)
foreach(_t ${XPARAM_FUZZ_TARGETS})
  add_executable(fuzz_${_t} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_target.cpp)
  target_link_libraries(fuzz_${_t} PRIVATE xparam_fuzz_runner)
  target_compile_definitions(fuzz_${_t} PRIVATE XPARAM_FUZZ_TARGET="${_t}")
  target_compile_options(fuzz_${_t} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${_t} PRIVATE -fsanitize=fuzzer)
endforeach()

# Writes the crafted seed meshes and the synthetic pair (tests/fuzz/make-seeds.sh).
add_executable(xparam-fuzz-make-seeds ${CMAKE_CURRENT_SOURCE_DIR}/make_seeds.cpp)
target_link_libraries(xparam-fuzz-make-seeds PRIVATE xparam_common_fuzz)
target_link_options(xparam-fuzz-make-seeds PRIVATE -fsanitize=fuzzer-no-link)
