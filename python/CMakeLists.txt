# `import posemap` (issue 28): a pybind11 module over the library layers
# (not the CLI), built into <build>/python/posemap beside its Python files, so
# that PYTHONPATH=<build>/python imports it from the build tree.
#
# Debian's python3 (/usr/bin/python3) is preferred: python3-numpy,
# python3-pybind11 and python3-pytest are installed for it, while another
# python3 first on PATH (pyenv, a venv) may lack them.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
set(posemap_python_missing "")
find_package(Python3 3.9 QUIET COMPONENTS Interpreter Development.Module NumPy)
if(NOT Python3_Interpreter_FOUND OR NOT Python3_Development.Module_FOUND)
  string(APPEND posemap_python_missing " python3-dev")
endif()
if(NOT Python3_NumPy_FOUND)
  string(APPEND posemap_python_missing " python3-numpy")
endif()
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT pybind11_FOUND)
  string(APPEND posemap_python_missing " pybind11-dev")
endif()
# A sanitized module cannot be loaded by an uninstrumented interpreter.
if(POSEMAP_SANITIZE)
  set(posemap_python_default OFF)
elseif(posemap_python_missing STREQUAL "")
  set(posemap_python_default ON)
else()
  set(posemap_python_default OFF)
endif()
option(POSEMAP_PYTHON "Build the Python module (import posemap; needs pybind11-dev, python3-dev, python3-numpy)"
       ${posemap_python_default})
if(NOT POSEMAP_PYTHON)
  if(POSEMAP_SANITIZE)
    message(STATUS "posemap: Python module off (not built under sanitizers)")
  else()
    message(STATUS "posemap: Python module off (POSEMAP_PYTHON; missing:${posemap_python_missing}; "
                   "apt-get install pybind11-dev python3-dev python3-numpy)")
  endif()
  return()
endif()
if(NOT posemap_python_missing STREQUAL "")
  message(FATAL_ERROR "POSEMAP_PYTHON=ON but missing:${posemap_python_missing} "
                      "(apt-get install pybind11-dev python3-dev python3-numpy, or -DPOSEMAP_PYTHON=OFF)")
endif()
message(STATUS "posemap: Python module on (${Python3_EXECUTABLE}, Python ${Python3_VERSION}, "
               "pybind11 ${pybind11_VERSION})")

# The static layer libraries go into a shared module: position-independent.
foreach(t base motion gp model maps synth)
  set_property(TARGET posemap_${t} PROPERTY POSITION_INDEPENDENT_CODE ON)
endforeach()

file(GLOB POSEMAP_PY_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pybind11_add_module(_posemap ${POSEMAP_PY_SRC})
target_link_libraries(_posemap PRIVATE posemap_synth posemap_maps posemap_model posemap_gp posemap_motion posemap_base
                                       Python3::NumPy)
target_compile_definitions(_posemap PRIVATE POSEMAP_VERSION="${PROJECT_VERSION}")
set(POSEMAP_PY_DIR ${CMAKE_CURRENT_BINARY_DIR}/posemap)
set_target_properties(_posemap PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${POSEMAP_PY_DIR})
# The pure-Python part (and the stubs) beside the compiled module.
file(GLOB POSEMAP_PY_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/posemap/*.py
     ${CMAKE_CURRENT_SOURCE_DIR}/posemap/*.pyi ${CMAKE_CURRENT_SOURCE_DIR}/posemap/py.typed)
foreach(f ${POSEMAP_PY_FILES})
  get_filename_component(n ${f} NAME)
  add_custom_command(TARGET _posemap POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${f} ${POSEMAP_PY_DIR}/${n} VERBATIM)
endforeach()
set(POSEMAP_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} CACHE INTERNAL "")

# Installed where Debian's python3 looks under the prefix: /usr →
# lib/python3/dist-packages; /usr/local (and others) →
# lib/python3.X/dist-packages (Debian's python3 reads
# /usr/local/lib/python3.X/dist-packages; another prefix needs PYTHONPATH).
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(posemap_py_install lib/python3/dist-packages)
else()
  set(posemap_py_install lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages)
endif()
set(POSEMAP_PYTHON_INSTALL_DIR ${posemap_py_install} CACHE STRING
    "Where cmake --install puts the posemap Python package (relative to the prefix)")
install(TARGETS _posemap LIBRARY DESTINATION ${POSEMAP_PYTHON_INSTALL_DIR}/posemap)
install(FILES ${POSEMAP_PY_FILES} DESTINATION ${POSEMAP_PYTHON_INSTALL_DIR}/posemap)
