file(GLOB POSEMAP_GP_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(posemap_gp STATIC ${POSEMAP_GP_SRC})
# OpenBLAS (Debian libopenblas-dev) for the Cholesky, inverse and products of
# the GP objective; it dispatches on the CPU at run time.
# Found as CMake's BLAS::BLAS target, not a path, so the exported package
# finds it again where it is installed (posemapConfig.cmake: find_dependency).
set(BLA_VENDOR OpenBLAS)
find_package(BLAS REQUIRED)
target_link_libraries(posemap_gp PUBLIC posemap_base PRIVATE BLAS::BLAS)
