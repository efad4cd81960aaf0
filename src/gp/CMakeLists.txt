file(GLOB POSEMAP_GP_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(posemap_gp STATIC ${POSEMAP_GP_SRC})
target_link_libraries(posemap_gp PUBLIC posemap_motion)
