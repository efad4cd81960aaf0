file(GLOB POSEMAP_GP_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(posemap_gp STATIC ${POSEMAP_GP_SRC})
# OpenBLAS (Debian libopenblas-dev) for the Cholesky, inverse and products of
# the GP objective; it dispatches on the CPU at run time.
find_library(POSEMAP_OPENBLAS_LIB NAMES openblas REQUIRED)
target_link_libraries(posemap_gp PUBLIC posemap_base PRIVATE ${POSEMAP_OPENBLAS_LIB})
