# libFuzzer harnesses (option DANCELM_BUILD_FUZZERS; the flags are in sanitizers.cmake): one
# executable per tests/fuzz/fuzz_*.cpp, so a new harness is a new file here plus its
# dictionary (fuzz_<name>.dict) and seeds (make_seeds.py). scripts/fuzz.sh runs them.
#
# ctest runs each harness once over its committed seeds (seeds/<name>/) and the regression
# inputs of crashes it found (tests/fixtures/fuzz/<name>/), under ASan and UBSan.
file(GLOB DANCELM_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(source ${DANCELM_FUZZ_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE dancelm_core)
  target_compile_options(${name} PRIVATE ${DANCELM_WARNINGS} -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_test(NAME ${name}.inputs
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_inputs.sh $<TARGET_FILE:${name}>
                   ${CMAKE_CURRENT_SOURCE_DIR}/seeds/${name}
                   ${PROJECT_SOURCE_DIR}/tests/fixtures/fuzz/${name})
endforeach()
