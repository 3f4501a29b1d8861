cmake_minimum_required(VERSION 3.18)
project(dancelm VERSION 0.1.0 LANGUAGES CXX)

# dancelm native code:
# - native/core: one static library per layer folder (base, motion, bvh, tokens, kernels,
#   model, generate), each with its sources listed in native/core/CMakeLists.txt and linked
#   in dependency order, so that an include of a higher layer fails to build; dancelm_core
#   links them all.
# - the Python module dancelm_native (native/python), the CLI `dancelm` (native/cli), the
#   GoogleTest suite (tests/native) and the libFuzzer harnesses (tests/fuzz) link
#   dancelm_core. Their sources are globbed per folder (one file per binding, subcommand or
#   test suite), so each can grow files without editing this file.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(DANCELM_BUILD_CLI "Build the dancelm command-line tool" ON)
option(DANCELM_BUILD_TESTS "Build the GoogleTest suite" ON)

set(PYBIND11_FINDPYTHON ON)
find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)
find_package(Eigen3 3.3 CONFIG REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(nlohmann_json 3.10 CONFIG REQUIRED)

# Warnings of our own code; DANCELM_WERROR (scripts/setup_env.sh and scripts/fuzz.sh, so
# scripts/test.sh, turn it on) makes them fail the build. Off by default, so that a newer
# compiler's new warning does not stop someone building the wheel.
option(DANCELM_WERROR "Treat warnings in dancelm's own code as errors" OFF)
set(DANCELM_WARNINGS -Wall -Wextra)
if(DANCELM_WERROR)
  list(APPEND DANCELM_WARNINGS -Werror)
endif()

# Sanitizer and fuzz builds (a separate build folder, e.g. build-fuzz; scripts/fuzz.sh and
# scripts/test.sh configure it): tests/fuzz/sanitizers.cmake sets the flags for every
# target defined below, so it comes before them.
option(DANCELM_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(DANCELM_BUILD_FUZZERS "Build the libFuzzer harnesses of tests/fuzz (clang; implies DANCELM_SANITIZE)" OFF)
if(DANCELM_SANITIZE OR DANCELM_BUILD_FUZZERS)
  include(${CMAKE_CURRENT_SOURCE_DIR}/tests/fuzz/sanitizers.cmake)
endif()

add_subdirectory(native/core)

file(GLOB DANCELM_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/native/python/*.cpp)
pybind11_add_module(dancelm_native ${DANCELM_PY_SOURCES})
target_link_libraries(dancelm_native PRIVATE dancelm_core)
target_compile_options(dancelm_native PRIVATE ${DANCELM_WARNINGS})
install(TARGETS dancelm_native LIBRARY DESTINATION .)

if(DANCELM_BUILD_CLI)
  file(GLOB DANCELM_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/native/cli/*.cpp)
  add_executable(dancelm ${DANCELM_CLI_SOURCES})
  target_link_libraries(dancelm PRIVATE dancelm_core)
  target_compile_options(dancelm PRIVATE ${DANCELM_WARNINGS})
endif()

if(DANCELM_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  file(GLOB DANCELM_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/native/*.cpp)
  add_executable(dancelm_tests ${DANCELM_TEST_SOURCES})
  target_link_libraries(dancelm_tests PRIVATE dancelm_core GTest::gtest GTest::gtest_main)
  target_compile_options(dancelm_tests PRIVATE ${DANCELM_WARNINGS})
  target_compile_definitions(dancelm_tests PRIVATE
    DANCELM_SHARED_DATA="${CMAKE_CURRENT_SOURCE_DIR}/../shared/data"
    DANCELM_FIXTURES="${CMAKE_CURRENT_SOURCE_DIR}/tests/fixtures")
  include(GoogleTest)
  gtest_discover_tests(dancelm_tests DISCOVERY_TIMEOUT 60)
endif()

if(DANCELM_BUILD_FUZZERS)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
