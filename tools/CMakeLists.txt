# `proxguard`: the offline multi-tool. Each subcommand lives in tools/proxguard/cmd_<name>.cpp
# and is registered in tools/proxguard/main.cpp.
file(GLOB PROXGUARD_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/proxguard/*.cpp)
add_executable(proxguard ${PROXGUARD_TOOL_SOURCES})
target_link_libraries(proxguard PRIVATE proxguard::core)
proxguard_setup_target(proxguard)
install(TARGETS proxguard RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# proxguardctl: client of the proxguardd control socket (docs/control-protocol.md).
add_executable(proxguardctl proxguardctl/main.cpp)
target_link_libraries(proxguardctl PRIVATE proxguard::core)
proxguard_setup_target(proxguardctl)
install(TARGETS proxguardctl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
