file(GLOB POSEMAP_MOTION_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(posemap_motion STATIC ${POSEMAP_MOTION_SRC})
target_link_libraries(posemap_motion PUBLIC posemap_base)
