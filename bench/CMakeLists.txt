# Benchmarks: one program per bench/*.cpp, each linked with libposemap.
file(GLOB bench_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${bench_srcs})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE posemap_lib benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE POSEMAP_BENCH_MOCAP_DIR="${POSEMAP_MOCAP_DIR}"
    POSEMAP_BENCH_DATA_DIR="${POSEMAP_BENCH_DIR}")
endforeach()
