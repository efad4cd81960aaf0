file(GLOB POSEMAP_MODEL_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(posemap_model STATIC ${POSEMAP_MODEL_SRC})
# The pose model: a GP (any LatentGp) over a skeleton and an encoding.
target_link_libraries(posemap_model PUBLIC posemap_gp posemap_motion)
