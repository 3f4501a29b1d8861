# ASan + UBSan for every target defined after this is included (CMakeLists.txt, options
# DANCELM_SANITIZE and DANCELM_BUILD_FUZZERS). A sanitizer build lives in its own build
# folder (scripts/fuzz.sh and scripts/test.sh use build-fuzz), configured with
# CMAKE_BUILD_TYPE=Debug so that Eigen's index asserts stay on.
#
# Any undefined behaviour aborts (-fno-sanitize-recover), so a fuzzer or a test sees it as a
# crash rather than a line in a log. -O1 keeps the suite and the fuzzers fast enough while
# the stack traces stay readable; -gline-tables-only gives those traces their file:line at
# a fraction of full debug info's compile and link time (test.sh builds this in CI).
set(DANCELM_SANITIZER_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
add_compile_options(${DANCELM_SANITIZER_FLAGS} -O1 -gline-tables-only)
add_link_options(${DANCELM_SANITIZER_FLAGS})

if(DANCELM_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "DANCELM_BUILD_FUZZERS needs clang (libFuzzer): configure with "
                        "-DCMAKE_CXX_COMPILER=clang++ (Debian packages clang, libclang-rt-14-dev)")
  endif()
  # Coverage instrumentation for libFuzzer in all code; the harnesses link libFuzzer's main
  # (tests/fuzz/CMakeLists.txt). Other executables (the GoogleTest suite) link without it:
  # the sanitizer runtime provides the coverage callbacks.
  add_compile_options(-fsanitize=fuzzer-no-link
                      -fsanitize-coverage-ignorelist=${CMAKE_CURRENT_LIST_DIR}/coverage_ignorelist.txt)
endif()

# The matrix-product kernels are built at -O0 in these builds (native/core/CMakeLists.txt):
# clang at -O1 with UBSan takes minutes over their unrolled templates.
