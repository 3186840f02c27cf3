# Installation and the Debian packages (`cpack -G DEB` in the build folder). Included at the end
# of the top CMakeLists.txt, after every target exists.
#
# Two packages, from three install components:
#   proxguard      (components programs + files; Section science)
#     /usr/bin/{proxguardd,proxguard,proxguardctl,proxguard-pxi-sim}   programs (default component)
#     /usr/share/man/man1/{proxguard,proxguardctl,proxguard-pxi-sim}.1.gz, man8/proxguardd.8.gz
#                                                    help2man pages (cmake/ManPages.cmake)
#     /etc/proxguard/proxguard.yaml                  conffile, from config/proxguard.yaml with
#                                                    sensor.source freenect and absolute data paths
#     /usr/share/proxguard/{robots,scenarios}/       robot and scenario descriptions
#     /lib/systemd/system/proxguardd.service         the unit
#     /usr/lib/sysusers.d/proxguard.conf             service user and group
#     /usr/lib/tmpfiles.d/proxguard.conf             /etc/proxguard writable by group proxguard
#     /usr/share/doc/proxguard/                      copyright, changelog.Debian.gz, docs
#     /usr/share/lintian/overrides/proxguard         justified lintian overrides
#   proxguard-dev  (component dev; Section libdevel; Depends: proxguard (= same version))
#     /usr/lib/libproxguard.a (debug info stripped), /usr/include/proxguard,
#     /usr/lib/cmake/proxguard                       find_package(proxguard) -> proxguard::core
#     /usr/share/doc/proxguard-dev/                  copyright, changelog.Debian.gz
#     /usr/share/lintian/overrides/proxguard-dev     the same overrides
# The component `files` needs no compiled target (only proxguard_package_files), so that
# tests/cli/install_layout.sh can install it from a freshly configured tree.
include(CMakePackageConfigHelpers)

set(PROXGUARD_INSTALL_DATADIR "/usr/share/proxguard" CACHE PATH
    "Absolute folder of the installed robots/ and scenarios/ (the installed config points here)")
set(PROXGUARD_SYSTEMD_UNITDIR "/lib/systemd/system" CACHE PATH "Where the systemd unit goes")
# sysusers.d(5) and tmpfiles.d(5) are read from <prefix>/lib for the prefixes /usr and /usr/local,
# never from a multiarch libdir (CMAKE_INSTALL_LIBDIR is lib/x86_64-linux-gnu with prefix /usr).
set(PROXGUARD_SYSUSERSDIR "lib/sysusers.d" CACHE STRING "sysusers.d folder, relative to the prefix")
set(PROXGUARD_TMPFILESDIR "lib/tmpfiles.d" CACHE STRING "tmpfiles.d folder, relative to the prefix")

# The Debian revision of the packages and their maintainer (Maintainer field, copyright,
# changelog). The changelog's newest entry must be for this version.
set(PROXGUARD_DEBIAN_REVISION 1)
set(PROXGUARD_DEBIAN_VERSION "${PROJECT_VERSION}-${PROXGUARD_DEBIAN_REVISION}")
set(PROXGUARD_MAINTAINER "proxguard maintainers <maintainers@proxguard.org>")
set(PROXGUARD_DEBIAN_DIR ${PROJECT_SOURCE_DIR}/cmake/debian)
file(STRINGS ${PROXGUARD_DEBIAN_DIR}/changelog PROXGUARD_CHANGELOG_TOP LIMIT_COUNT 1)
if(NOT PROXGUARD_CHANGELOG_TOP MATCHES "^proxguard \\(${PROXGUARD_DEBIAN_VERSION}\\) ")
  message(FATAL_ERROR "cmake/debian/changelog: the newest entry is '${PROXGUARD_CHANGELOG_TOP}'; it must be "
                      "for version ${PROXGUARD_DEBIAN_VERSION} (project version ${PROJECT_VERSION}, Debian "
                      "revision ${PROXGUARD_DEBIAN_REVISION}): add an entry at the top")
endif()

# --- find_package(proxguard): component dev ---
install(TARGETS proxguard_core EXPORT proxguardTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# `cmake --install --strip` and cpack (CPACK_STRIP_FILES) strip the programs but not a static
# library: drop its debug sections here (as Debian's dh_strip does; 134 MB -> a few MB). The
# manifest holds the path without DESTDIR (which cpack sets).
install(CODE "
  if(CMAKE_INSTALL_DO_STRIP)
    foreach(f IN LISTS CMAKE_INSTALL_MANIFEST_FILES)
      if(f MATCHES \"/libproxguard[.]a$\")
        execute_process(COMMAND \"${CMAKE_STRIP}\" --strip-debug --remove-section=.comment
                                --remove-section=.note --enable-deterministic-archives \"\$ENV{DESTDIR}\${f}\"
                        RESULT_VARIABLE rc)
        if(NOT rc EQUAL 0)
          message(FATAL_ERROR \"strip --strip-debug \$ENV{DESTDIR}\${f} failed (\${rc})\")
        endif()
      endif()
    endforeach()
  endif()" COMPONENT dev)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/lib/include/proxguard DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        COMPONENT dev PATTERN yaml_reader.hpp EXCLUDE)
set(PROXGUARD_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/proxguard)
install(EXPORT proxguardTargets NAMESPACE proxguard:: DESTINATION ${PROXGUARD_CMAKE_DIR} COMPONENT dev)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/proxguardConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/proxguardConfig.cmake INSTALL_DESTINATION ${PROXGUARD_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/proxguardConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/proxguardConfig.cmake ${PROJECT_BINARY_DIR}/proxguardConfigVersion.cmake
        DESTINATION ${PROXGUARD_CMAKE_DIR} COMPONENT dev)

# --- configuration and data: component files ---
set(PROXGUARD_INSTALLED_CONFIG ${PROJECT_BINARY_DIR}/packaging/proxguard.yaml)
add_custom_command(OUTPUT ${PROXGUARD_INSTALLED_CONFIG}
  COMMAND ${CMAKE_COMMAND} -DIN=${PROJECT_SOURCE_DIR}/config/proxguard.yaml -DOUT=${PROXGUARD_INSTALLED_CONFIG}
          -DDATADIR=${PROXGUARD_INSTALL_DATADIR} -P ${PROJECT_SOURCE_DIR}/cmake/InstalledConfig.cmake
  DEPENDS ${PROJECT_SOURCE_DIR}/config/proxguard.yaml ${PROJECT_SOURCE_DIR}/cmake/InstalledConfig.cmake
  COMMENT "installed config: sensor.source freenect, paths under ${PROXGUARD_INSTALL_DATADIR}")
install(FILES ${PROXGUARD_INSTALLED_CONFIG} DESTINATION /etc/proxguard COMPONENT files)
foreach(dir robots scenarios)
  if(EXISTS ${PROJECT_SOURCE_DIR}/config/${dir})
    install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/${dir} DESTINATION ${PROXGUARD_INSTALL_DATADIR} COMPONENT files)
  endif()
endforeach()

# --- systemd: component files ---
install(FILES ${PROJECT_SOURCE_DIR}/systemd/proxguardd.service DESTINATION ${PROXGUARD_SYSTEMD_UNITDIR}
        COMPONENT files)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/proxguard.sysusers DESTINATION ${PROXGUARD_SYSUSERSDIR}
        RENAME proxguard.conf COMPONENT files)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/proxguard.tmpfiles DESTINATION ${PROXGUARD_TMPFILESDIR}
        RENAME proxguard.conf COMPONENT files)

# --- documentation: copyright and changelog.Debian.gz in each package's doc folder ---
find_program(PROXGUARD_GZIP gzip REQUIRED)
set(PROXGUARD_CHANGELOG_GZ ${PROJECT_BINARY_DIR}/packaging/changelog.Debian.gz)
# gzip -9n: no name or time stamp in the header, so the same changelog gives the same bytes.
add_custom_command(OUTPUT ${PROXGUARD_CHANGELOG_GZ}
  COMMAND ${PROXGUARD_GZIP} -9nc ${PROXGUARD_DEBIAN_DIR}/changelog > ${PROXGUARD_CHANGELOG_GZ}
  DEPENDS ${PROXGUARD_DEBIAN_DIR}/changelog
  COMMENT "changelog.Debian.gz from cmake/debian/changelog")
add_custom_target(proxguard_package_files ALL DEPENDS ${PROXGUARD_INSTALLED_CONFIG} ${PROXGUARD_CHANGELOG_GZ})
install(FILES ${PROXGUARD_DEBIAN_DIR}/copyright ${PROXGUARD_CHANGELOG_GZ}
        DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/doc/proxguard COMPONENT files)
install(FILES ${PROJECT_SOURCE_DIR}/docs/control-protocol.md ${PROJECT_SOURCE_DIR}/docs/configuration.md
              ${PROJECT_SOURCE_DIR}/docs/operations.md
        DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/doc/proxguard COMPONENT files OPTIONAL)
install(FILES ${PROXGUARD_DEBIAN_DIR}/copyright ${PROXGUARD_CHANGELOG_GZ}
        DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/doc/proxguard-dev COMPONENT dev)
install(FILES ${PROXGUARD_DEBIAN_DIR}/lintian-overrides DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/lintian/overrides
        RENAME proxguard COMPONENT files)
install(FILES ${PROXGUARD_DEBIAN_DIR}/lintian-overrides DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/lintian/overrides
        RENAME proxguard-dev COMPONENT dev)

# --- manual pages: component programs ---
include(${PROJECT_SOURCE_DIR}/cmake/ManPages.cmake)

# --- Debian packages ---
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME proxguard)
set(CPACK_PACKAGE_VENDOR "proxguard")
set(CPACK_PACKAGE_CONTACT "${PROXGUARD_MAINTAINER}")
# Empty: each package has its own synopsis (the first line of its description below); CPackDeb
# would put a non-empty summary in front of both.
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_PACKAGE_RELEASE ${PROXGUARD_DEBIAN_REVISION})
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL programs files dev)
set(CPACK_COMPONENTS_GROUPING ONE_PER_GROUP)
set(CPACK_COMPONENT_PROGRAMS_GROUP runtime)
set(CPACK_COMPONENT_FILES_GROUP runtime)
set(CPACK_COMPONENT_DEV_GROUP devel)

set(CPACK_DEBIAN_RUNTIME_PACKAGE_NAME proxguard)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SECTION science)
# libjs-three: the live view serves its three.js (view.three_dir, docs/view.md).
set(CPACK_DEBIAN_RUNTIME_PACKAGE_DEPENDS "systemd (>= 247), libjs-three")
set(CPACK_DEBIAN_RUNTIME_DESCRIPTION [=[real-time collision avoidance for robot arms with a depth camera
proxguard keeps a robot arm with passive safety joints clear of obstacles seen
by a Kinect depth camera, and prepares the arm for a safe collision when one
cannot be avoided.
This package holds the proxguardd systemd service, the proxguardctl control
client, the proxguard offline tool, the proxguard-pxi-sim PXI simulator, the
robot and scenario descriptions and the configuration in /etc/proxguard.]=])
set(CPACK_DEBIAN_DEVEL_PACKAGE_NAME proxguard-dev)
set(CPACK_DEBIAN_DEVEL_PACKAGE_SECTION libdevel)
# find_package(proxguard) finds these (cmake/proxguardConfig.cmake.in).
set(CPACK_DEBIAN_DEVEL_PACKAGE_DEPENDS
    "proxguard (= ${PROXGUARD_DEBIAN_VERSION}), libeigen3-dev (>= 3.4), libyaml-cpp-dev, nlohmann-json3-dev, libpng-dev, libhwy-dev, liburdfdom-dev, libassimp-dev, pkg-config")
set(CPACK_DEBIAN_DEVEL_DESCRIPTION [=[development files of proxguard (static library proxguard::core)
proxguard keeps a robot arm with passive safety joints clear of obstacles seen
by a Kinect depth camera, and prepares the arm for a safe collision when one
cannot be avoided.
This package holds the algorithms as the static C++ library proxguard::core,
its headers and the CMake package files: find_package(proxguard).]=])

configure_file(${PROXGUARD_DEBIAN_DIR}/conffiles ${PROJECT_BINARY_DIR}/debian/conffiles COPYONLY)
foreach(script postinst prerm postrm)
  configure_file(${PROXGUARD_DEBIAN_DIR}/${script} ${PROJECT_BINARY_DIR}/debian/${script} COPYONLY
                 FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
endforeach()
set(CPACK_DEBIAN_RUNTIME_PACKAGE_CONTROL_EXTRA
    ${PROJECT_BINARY_DIR}/debian/conffiles ${PROJECT_BINARY_DIR}/debian/postinst
    ${PROJECT_BINARY_DIR}/debian/prerm ${PROJECT_BINARY_DIR}/debian/postrm)
include(CPack)
