# The application layer: CLI commands (cmd_*.cpp), the HTTP server, embedded web assets.
file(GLOB POSEMAP_APP_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM POSEMAP_APP_SRC ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(posemap_app STATIC ${POSEMAP_APP_SRC})
target_include_directories(posemap_app PUBLIC ${HTTPLIB_INCLUDE_DIR})
target_link_libraries(posemap_app PUBLIC posemap_synth CLI11::CLI11)
target_compile_definitions(posemap_app PUBLIC POSEMAP_VERSION="${PROJECT_VERSION}")
# The studio: web/dist embedded as a generated source; Debian's httplib is a
# compiled library (libcpp-httplib) and needs threads.
include(${CMAKE_CURRENT_SOURCE_DIR}/web_assets.cmake)
# Its header must see the library's own feature macros (they change the
# classes' layout): take them from cpp-httplib.pc.
find_library(HTTPLIB_LIBRARY NAMES cpp-httplib)
if(HTTPLIB_LIBRARY)
  find_package(PkgConfig QUIET)
  if(PKG_CONFIG_FOUND)
    pkg_check_modules(CPPHTTPLIB QUIET cpp-httplib)
  endif()
  if(CPPHTTPLIB_FOUND)
    target_compile_options(posemap_app PUBLIC ${CPPHTTPLIB_CFLAGS_OTHER})
  else()
    target_compile_definitions(posemap_app PUBLIC CPPHTTPLIB_OPENSSL_SUPPORT CPPHTTPLIB_ZLIB_SUPPORT
                                                  CPPHTTPLIB_BROTLI_SUPPORT)
  endif()
  target_link_libraries(posemap_app PUBLIC ${HTTPLIB_LIBRARY})
endif()
# The studio's transport (server_http.cpp): Boost.Beast/Asio, header-only.
find_package(Boost 1.74 REQUIRED)
target_link_libraries(posemap_app PUBLIC Threads::Threads Boost::headers)
# GCC 12 at -O2 with the sanitizers reports std::regex's inner std::function
# as "maybe uninitialized" (a false positive inside libstdc++'s <regex>, in
# the route table of this file only).  Under ThreadSanitizer GCC 12 warns
# (-Wtsan) that Asio's atomic_thread_fence is not instrumented.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/server_http.cpp PROPERTIES COMPILE_OPTIONS
                            "-Wno-maybe-uninitialized;$<$<CXX_COMPILER_ID:GNU>:-Wno-tsan>")

add_executable(posemap main.cpp)
target_link_libraries(posemap PRIVATE posemap_app)
# The program sits at the top of the build folder: build/posemap.
set_target_properties(posemap PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
# The sample clips beside the program (build/samples), where `posemap demo`
# finds them without knowing the source tree.
add_custom_command(TARGET posemap POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${PROJECT_SOURCE_DIR}/samples ${PROJECT_BINARY_DIR}/samples
  COMMENT "samples beside the program")
