cmake_minimum_required(VERSION 3.25)
project(posemap VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

# OFF, ON or address (AddressSanitizer + UndefinedBehaviorSanitizer), or
# thread (ThreadSanitizer: scripts/build.sh tsan, for the studio's threads).
set(POSEMAP_SANITIZE OFF CACHE STRING "Sanitizers: OFF, ON/address (ASan + UBSan) or thread (TSan)")
set_property(CACHE POSEMAP_SANITIZE PROPERTY STRINGS OFF ON address thread)
option(POSEMAP_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(POSEMAP_BENCH "Build the benchmarks" ON)
option(POSEMAP_WEB "Embed the built web front end (web/dist) in the binary" ON)
# CTest's switch: -DBUILD_TESTING=OFF builds the library and the program only.
option(BUILD_TESTING "Build the test programs" ON)

# Where the shared mocap clips live; tests that need them skip when it is absent.
set(POSEMAP_MOCAP_DIR "${CMAKE_SOURCE_DIR}/../shared/mocap" CACHE PATH "Folder of shared BVH clips")
set(POSEMAP_BENCH_DIR "${CMAKE_SOURCE_DIR}/../shared/bench" CACHE PATH "Folder of peer reference data")

add_compile_options(-Wall -Wextra -Wpedantic -Werror)
# Release is -O2, stated here instead of overriding CMake's -O3 behind its
# back: g++ 12 at -O3 reports false -Wrestrict errors inside std::string
# (GCC bug 105329), and the heavy numbers run in OpenBLAS either way.
# -DCMAKE_CXX_FLAGS_RELEASE=... still chooses otherwise.
if(NOT DEFINED CACHE{CMAKE_CXX_FLAGS_RELEASE} OR CMAKE_CXX_FLAGS_RELEASE STREQUAL "-O3 -DNDEBUG")
  set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG" CACHE STRING "Release flags (see above)" FORCE)
endif()
string(TOLOWER "${POSEMAP_SANITIZE}" posemap_sanitize)
if(posemap_sanitize STREQUAL "thread")
  add_compile_options(-fsanitize=thread)
  add_link_options(-fsanitize=thread)
elseif(posemap_sanitize MATCHES "^(on|yes|true|1|address)$")
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
elseif(POSEMAP_SANITIZE)
  message(FATAL_ERROR "POSEMAP_SANITIZE=${POSEMAP_SANITIZE}: use OFF, ON, address or thread")
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(fmt REQUIRED)
find_package(Threads REQUIRED)
if(BUILD_TESTING)
  find_package(GTest REQUIRED)
endif()
find_path(HTTPLIB_INCLUDE_DIR httplib.h REQUIRED)
find_path(STB_INCLUDE_DIR stb/stb_image_write.h REQUIRED)

if(BUILD_TESTING)
  enable_testing()
endif()

# One static library per layer; a layer links only the layers below it:
# base < motion, gp < model < maps < synth < app.  tests/check_layers.sh enforces the
# same rule on #include lines.
add_subdirectory(src/base)
add_subdirectory(src/motion)
add_subdirectory(src/gp)
add_subdirectory(src/model)
add_subdirectory(src/maps)
add_subdirectory(src/synth)
add_subdirectory(src/app)

# libposemap: everything below the application layer, for programs that embed it.
add_library(posemap_lib INTERFACE)
target_link_libraries(posemap_lib INTERFACE posemap_synth posemap_maps posemap_model posemap_gp posemap_motion posemap_base)

# `import posemap` (python/): on where pybind11, python3-dev and numpy are found.
add_subdirectory(python)

# `cmake --install`: the program, the sample clips, libposemap's static
# libraries and headers, and a package config so that another project can
# `find_package(posemap)` and link `posemap::posemap` (see examples/).
include(cmake/install.cmake)
include(cmake/package.cmake)

if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
if(POSEMAP_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
if(POSEMAP_FUZZ)
  add_subdirectory(fuzz)
endif()
