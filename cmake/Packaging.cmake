# Installation and the Debian package (cpack -G DEB). Included at the end of the top
# CMakeLists.txt, after every target exists.
#
# Layout of the package:
#   /usr/bin/{proxguard,proxguardctl,proxguardd}   binaries (proxguardd: installed by daemon/)
#   /etc/proxguard/proxguard.yaml                  conffile, generated from config/proxguard.yaml
#                                                  with robots/ and scenarios/ made absolute
#   /usr/share/proxguard/{robots,scenarios}/       robot and scenario descriptions
#   /lib/systemd/system/proxguardd.service         the unit
#   /usr/lib/sysusers.d/proxguard.conf             service user and group
#   /usr/lib/tmpfiles.d/proxguard.conf             /etc/proxguard writable by group proxguard
#   /usr/share/doc/proxguard/                      control-protocol.md, configuration.md
#   /usr/lib/libproxguard.a, /usr/include/proxguard, /usr/lib/cmake/proxguard  find_package(proxguard)
include(CMakePackageConfigHelpers)

set(PROXGUARD_INSTALL_DATADIR "/usr/share/proxguard" CACHE PATH
    "Absolute folder of the installed robots/ and scenarios/ (the installed config points here)")
set(PROXGUARD_SYSTEMD_UNITDIR "/lib/systemd/system" CACHE PATH "Where the systemd unit goes")

# --- find_package(proxguard) ---
install(TARGETS proxguard_core EXPORT proxguardTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/lib/include/proxguard DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        PATTERN yaml_reader.hpp EXCLUDE)
set(PROXGUARD_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/proxguard)
install(EXPORT proxguardTargets NAMESPACE proxguard:: DESTINATION ${PROXGUARD_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/proxguardConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/proxguardConfig.cmake INSTALL_DESTINATION ${PROXGUARD_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/proxguardConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/proxguardConfig.cmake ${PROJECT_BINARY_DIR}/proxguardConfigVersion.cmake
        DESTINATION ${PROXGUARD_CMAKE_DIR})

# --- configuration and data ---
set(PROXGUARD_INSTALLED_CONFIG ${PROJECT_BINARY_DIR}/packaging/proxguard.yaml)
add_custom_command(OUTPUT ${PROXGUARD_INSTALLED_CONFIG}
  COMMAND ${CMAKE_COMMAND} -DIN=${PROJECT_SOURCE_DIR}/config/proxguard.yaml -DOUT=${PROXGUARD_INSTALLED_CONFIG}
          -DDATADIR=${PROXGUARD_INSTALL_DATADIR} -P ${PROJECT_SOURCE_DIR}/cmake/InstalledConfig.cmake
  DEPENDS ${PROJECT_SOURCE_DIR}/config/proxguard.yaml ${PROJECT_SOURCE_DIR}/cmake/InstalledConfig.cmake
  COMMENT "installed config with paths under ${PROXGUARD_INSTALL_DATADIR}")
add_custom_target(proxguard_installed_config ALL DEPENDS ${PROXGUARD_INSTALLED_CONFIG})
install(FILES ${PROXGUARD_INSTALLED_CONFIG} DESTINATION /etc/proxguard)
foreach(dir robots scenarios)
  if(EXISTS ${PROJECT_SOURCE_DIR}/config/${dir})
    install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/${dir} DESTINATION ${PROXGUARD_INSTALL_DATADIR})
  endif()
endforeach()

# --- systemd ---
install(FILES ${PROJECT_SOURCE_DIR}/systemd/proxguardd.service DESTINATION ${PROXGUARD_SYSTEMD_UNITDIR})
install(FILES ${PROJECT_SOURCE_DIR}/systemd/proxguard.sysusers DESTINATION ${CMAKE_INSTALL_LIBDIR}/sysusers.d
        RENAME proxguard.conf)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/proxguard.tmpfiles DESTINATION ${CMAKE_INSTALL_LIBDIR}/tmpfiles.d
        RENAME proxguard.conf)
install(FILES ${PROJECT_SOURCE_DIR}/docs/control-protocol.md ${PROJECT_SOURCE_DIR}/docs/configuration.md
        DESTINATION ${CMAKE_INSTALL_DOCDIR} OPTIONAL)

# --- Debian package ---
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME proxguard)
set(CPACK_PACKAGE_VENDOR "proxguard")
set(CPACK_PACKAGE_CONTACT "proxguard maintainers <proxguard@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "systemd (>= 247)")
set(CPACK_DEBIAN_PACKAGE_SUGGESTS
    "libeigen3-dev, libyaml-cpp-dev, libspdlog-dev, nlohmann-json3-dev, libpng-dev, libhwy-dev")
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION
    "Depth-camera collision avoidance and preparation for safe collision for robot arms with passive safety joints: the proxguardd systemd service, the proxguardctl status client, the proxguard offline tool and the proxguard::core C++ library (find_package(proxguard)).")
configure_file(${PROJECT_SOURCE_DIR}/cmake/debian/conffiles ${PROJECT_BINARY_DIR}/debian/conffiles COPYONLY)
foreach(script postinst prerm postrm)
  configure_file(${PROJECT_SOURCE_DIR}/cmake/debian/${script} ${PROJECT_BINARY_DIR}/debian/${script} COPYONLY
                 FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
endforeach()
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${PROJECT_BINARY_DIR}/debian/conffiles ${PROJECT_BINARY_DIR}/debian/postinst
    ${PROJECT_BINARY_DIR}/debian/prerm ${PROJECT_BINARY_DIR}/debian/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
