# An out-of-tree program that does posemap's whole job with the installed
# library: BVH clips -> Scaled GPLVM -> pose maps -> a query -> a new BVH clip.
#   cmake --install build --prefix /opt/posemap
#   cmake -S examples/synth_bvh -B /tmp/sb -DCMAKE_PREFIX_PATH=/opt/posemap && cmake --build /tmp/sb
#   /tmp/sb/synth_bvh out.bvh /opt/posemap/share/posemap/samples/*.bvh
cmake_minimum_required(VERSION 3.25)
project(synth_bvh LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(posemap 0.1 REQUIRED)
add_executable(synth_bvh main.cpp)
target_link_libraries(synth_bvh PRIVATE posemap::posemap)
