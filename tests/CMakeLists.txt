find_package(GTest REQUIRED)
include(GoogleTest)

# Unit tests: tests/test_<module>.cpp -> one executable each, linked against every library.
file(GLOB _tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
list(SORT _tests)
foreach(_src ${_tests})
  get_filename_component(_name ${_src} NAME_WE)
  add_executable(${_name} ${_src} ${CMAKE_CURRENT_SOURCE_DIR}/test_support.cc)
  target_link_libraries(${_name} PRIVATE ${XPARAM_STAGE_LIBS} xparam_common GTest::gtest_main)
  target_include_directories(${_name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${_name} PRIVATE
    XPARAM_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    XPARAM_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  set_target_properties(${_name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${_name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "XPARAM_BIN_DIR=${CMAKE_BINARY_DIR}/bin;XPARAM_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
endforeach()

# Integration tests: tests/cli/*.sh run the executables and the Makefile.
file(GLOB _scripts CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.sh)
list(SORT _scripts)
foreach(_s ${_scripts})
  get_filename_component(_name ${_s} NAME_WE)
  add_test(NAME cli.${_name} COMMAND bash ${_s})
  set_tests_properties(cli.${_name} PROPERTIES
    ENVIRONMENT "XPARAM_BIN_DIR=${CMAKE_BINARY_DIR}/bin;XPARAM_SOURCE_DIR=${CMAKE_SOURCE_DIR};XPARAM_BUILD_DIR=${CMAKE_BINARY_DIR}"
    TIMEOUT 900)
endforeach()
