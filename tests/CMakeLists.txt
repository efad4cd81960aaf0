include(GoogleTest)

# One test program per layer, from every *_test.cpp in tests/<layer>/.
function(posemap_layer_tests layer lib)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/*_test.cpp)
  if(NOT srcs)
    return()
  endif()
  add_executable(${layer}_tests ${srcs})
  target_link_libraries(${layer}_tests PRIVATE ${lib} GTest::gtest_main GTest::gmock)
  target_include_directories(${layer}_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${layer}_tests PRIVATE
    POSEMAP_TEST_MOCAP_DIR="${POSEMAP_MOCAP_DIR}"
    POSEMAP_TEST_BENCH_DIR="${POSEMAP_BENCH_DIR}"
    POSEMAP_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    POSEMAP_TEST_BINARY="$<TARGET_FILE:posemap>")
  # Only the CLI tests run the program; the others need not wait for it.
  if(layer STREQUAL "app")
    add_dependencies(${layer}_tests posemap)
  endif()
  gtest_discover_tests(${layer}_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${layer})
endfunction()

posemap_layer_tests(base posemap_base)
posemap_layer_tests(motion posemap_motion)
# The GP tests take some of their data from real clips (motion/ features).
posemap_layer_tests(gp "posemap_gp;posemap_motion")
posemap_layer_tests(model posemap_model)
posemap_layer_tests(maps posemap_maps)
posemap_layer_tests(synth posemap_synth)
posemap_layer_tests(app posemap_app)

# The installed package used by an out-of-tree project (not under the
# sanitizers: the example is built without them).
if(NOT POSEMAP_SANITIZE)
  add_test(NAME install_example COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/install_example.sh
           ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(install_example PROPERTIES LABELS install TIMEOUT 300)
  # The .deb of the whole, unpacked into a scratch root, runs the demo.
  add_test(NAME deb_package COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/deb_package.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(deb_package PROPERTIES LABELS install TIMEOUT 300)
endif()

add_test(NAME layering COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.sh ${PROJECT_SOURCE_DIR}/src)
# No file in src/ over 600 lines, no function over 120 (issue 9), with a
# short allow-list in the script (files others are reworking).
find_program(POSEMAP_PYTHON3 python3)
if(POSEMAP_PYTHON3)
  add_test(NAME sizes COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_sizes.sh ${PROJECT_SOURCE_DIR}/src)
endif()

# The studio end to end in a real browser (tests/web/studio.test.mjs, Debian's
# chromium + playwright-core from web/node_modules); it exits 77 (skipped)
# when either is missing.  Screenshots go to <build>/test-artifacts.
find_program(POSEMAP_NODE node)
if(POSEMAP_NODE)
  add_test(NAME web_studio COMMAND ${POSEMAP_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/web/studio.test.mjs $<TARGET_FILE:posemap>)
  set_tests_properties(web_studio PROPERTIES LABELS web SKIP_RETURN_CODE 77 TIMEOUT 600
    ENVIRONMENT "POSEMAP_TEST_ARTIFACTS=${PROJECT_BINARY_DIR}/test-artifacts")
endif()

# The Python module's pytest suite (python/tests) on the samples, compared with
# the CLI's files; shared-clip cases skip without ../shared/mocap.  Labelled
# `slow` as well as `python`: the ASan step (ctest -LE "slow|web") leaves it
# out, since the module is not built under sanitizers (a Python interpreter
# under ASan is not workable).
if(TARGET _posemap)
  add_test(NAME python_tests
           COMMAND ${POSEMAP_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/python/tests)
  set_tests_properties(python_tests PROPERTIES LABELS "python;slow" TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;POSEMAP_BINARY=$<TARGET_FILE:posemap>;POSEMAP_MOCAP_DIR=${POSEMAP_MOCAP_DIR}")
endif()
