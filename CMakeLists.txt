cmake_minimum_required(VERSION 3.16)
project(xparam LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(XPARAM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(XPARAM_BUILD_TESTS "Build the unit and integration tests" ON)

add_compile_options(-Wall -Wextra)
if(XPARAM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.2 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenMesh REQUIRED)
find_package(Threads REQUIRED)
find_path(STB_INCLUDE_DIR stb_image_write.h PATH_SUFFIXES stb REQUIRED)

# Version: git describe at configure time (re-run cmake to refresh).
execute_process(COMMAND git describe --always --tags --dirty
                WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                OUTPUT_VARIABLE XPARAM_VERSION OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET RESULT_VARIABLE _git_rc)
if(NOT _git_rc EQUAL 0 OR XPARAM_VERSION STREQUAL "")
  set(XPARAM_VERSION "0.1.0-unknown")
endif()
configure_file(common/version.h.in ${CMAKE_BINARY_DIR}/generated/common/version.h @ONLY)

# --- common library -------------------------------------------------------------------------
file(GLOB XPARAM_COMMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/common/*.cpp)
add_library(xparam_common STATIC ${XPARAM_COMMON_SOURCES})
target_include_directories(xparam_common PUBLIC ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated
                                                ${STB_INCLUDE_DIR})
target_link_libraries(xparam_common PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json CLI11::CLI11
                                           OpenMeshCore Threads::Threads)
target_compile_definitions(xparam_common PUBLIC _USE_MATH_DEFINES)

# --- stages: stages/<name>/main.cpp -> xparam-<name>; other .cpp -> xparam_<name>_lib -----------
set(XPARAM_STAGE_LIBS "")
file(GLOB _stage_dirs LIST_DIRECTORIES true ${CMAKE_SOURCE_DIR}/stages/*)
list(SORT _stage_dirs)
foreach(_dir ${_stage_dirs})
  if(IS_DIRECTORY ${_dir} AND EXISTS ${_dir}/main.cpp)
    get_filename_component(_name ${_dir} NAME)
    file(GLOB _srcs CONFIGURE_DEPENDS ${_dir}/*.cpp)
    list(REMOVE_ITEM _srcs ${_dir}/main.cpp)
    if(_srcs)
      add_library(xparam_${_name}_lib STATIC ${_srcs})
      target_link_libraries(xparam_${_name}_lib PUBLIC xparam_common)
      list(APPEND XPARAM_STAGE_LIBS xparam_${_name}_lib)
      add_executable(xparam-${_name} ${_dir}/main.cpp)
      target_link_libraries(xparam-${_name} PRIVATE xparam_${_name}_lib)
    else()
      add_executable(xparam-${_name} ${_dir}/main.cpp)
      target_link_libraries(xparam-${_name} PRIVATE xparam_common)
    endif()
    set_target_properties(xparam-${_name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  endif()
endforeach()

# --- tests -----------------------------------------------------------------------------------
if(XPARAM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
