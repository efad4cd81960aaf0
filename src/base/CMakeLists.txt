file(GLOB POSEMAP_BASE_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(posemap_base STATIC ${POSEMAP_BASE_SRC})
target_include_directories(posemap_base PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>
                                              $<INSTALL_INTERFACE:include/posemap>
                                       PRIVATE ${STB_INCLUDE_DIR})
target_link_libraries(posemap_base PUBLIC Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json Threads::Threads)
