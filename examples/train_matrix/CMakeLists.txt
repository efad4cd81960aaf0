# An out-of-tree program that uses an installed posemap:
#   cmake --install build --prefix /opt/posemap
#   cmake -S examples/train_matrix -B /tmp/ex -DCMAKE_PREFIX_PATH=/opt/posemap && cmake --build /tmp/ex
#   /tmp/ex/train_matrix data.txt
cmake_minimum_required(VERSION 3.25)
project(train_matrix LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(posemap 0.1 REQUIRED)
add_executable(train_matrix main.cpp)
target_link_libraries(train_matrix PRIVATE posemap::posemap)
