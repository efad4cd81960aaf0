# A Debian package of the whole (`cpack -G DEB` in the build folder): the
# program, the samples, libposemap's static libraries, headers and package
# files, and the Python module where it was built.  The program's run-time
# libraries come from dpkg-shlibdeps; the headers need the -dev packages of
# the libraries they include.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME posemap)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "posemap maintainers <maintainers@posemap.invalid>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Pose maps and motion synthesis from motion-capture clips (Scaled GPLVM)")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION graphics)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "libeigen3-dev (>= 3.4), libfmt-dev, nlohmann-json3-dev, libopenblas-dev")
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "python3-numpy, python3-matplotlib")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
include(CPack)
