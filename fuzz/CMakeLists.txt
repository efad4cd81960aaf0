# libFuzzer target for the BVH reader (clang only; configured with
# -DPOSEMAP_FUZZ=ON by `scripts/build.sh fuzz`).  The reader's sources are
# compiled into the fuzzer itself so they get coverage instrumentation; the
# sanitizers are added here because the project-wide ones are off in that build.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "POSEMAP_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

set(fuzz_flags -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
add_executable(bvh_fuzzer
  bvh_fuzzer.cpp
  ${PROJECT_SOURCE_DIR}/src/motion/bvh.cpp
  ${PROJECT_SOURCE_DIR}/src/motion/bvh_clip.cpp
  ${PROJECT_SOURCE_DIR}/src/motion/fk.cpp
  ${PROJECT_SOURCE_DIR}/src/motion/fk_runtime.cpp
  ${PROJECT_SOURCE_DIR}/src/motion/skeleton.cpp)
target_include_directories(bvh_fuzzer PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_options(bvh_fuzzer PRIVATE ${fuzz_flags})
target_link_options(bvh_fuzzer PRIVATE ${fuzz_flags})
target_link_libraries(bvh_fuzzer PRIVATE posemap_base Eigen3::Eigen fmt::fmt)

# A short bounded run in the test suite (label "fuzz").  New inputs go to a
# scratch corpus in the build folder; the seeds in the repository stay as they are.
set(work_corpus ${CMAKE_CURRENT_BINARY_DIR}/bvh_corpus)
file(MAKE_DIRECTORY ${work_corpus})
add_test(NAME bvh_fuzz
  COMMAND bvh_fuzzer -max_total_time=30 -max_len=4096 -rss_limit_mb=2048 -timeout=10
          -dict=${CMAKE_CURRENT_SOURCE_DIR}/bvh.dict
          -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/
          ${work_corpus} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/bvh)
set_tests_properties(bvh_fuzz PROPERTIES LABELS "fuzz" TIMEOUT 180)
