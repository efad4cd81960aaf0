file(GLOB POSEMAP_SYNTH_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(posemap_synth STATIC ${POSEMAP_SYNTH_SRC})
target_link_libraries(posemap_synth PUBLIC posemap_maps)
