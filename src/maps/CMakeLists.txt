file(GLOB POSEMAP_MAPS_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(posemap_maps STATIC ${POSEMAP_MAPS_SRC})
target_link_libraries(posemap_maps PUBLIC posemap_model)
