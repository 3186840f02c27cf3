# The command-line layer of every program (tools/common/cli.hpp), also linked by proxguardd.
add_subdirectory(common)

# `proxguard`: the offline multi-tool. Each subcommand lives in tools/proxguard/cmd_<name>.cpp
# and is registered in tools/proxguard/main.cpp.
file(GLOB PROXGUARD_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/proxguard/*.cpp)
add_executable(proxguard ${PROXGUARD_TOOL_SOURCES})
# proxguard::runtime: `proxguard view` serves the daemon's view page (daemon/ops/view_server.hpp).
target_link_libraries(proxguard PRIVATE proxguard_cli proxguard::runtime proxguard::core Boost::headers Threads::Threads)
target_compile_options(proxguard PRIVATE -Wno-null-dereference)  # Boost.Asio 1.74 with GCC 12, as proxguardd
# `proxguard bench` (bench_runtime.cpp) loads the source tree's SS-Arm I for the control cases
# (override: $PROXGUARD_BENCH_ROBOT).
target_compile_definitions(proxguard PRIVATE PROXGUARD_SOURCE_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
proxguard_setup_target(proxguard)
install(TARGETS proxguard RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# `proxguard-pxi-sim`: the PXI side of the link (TCP server, cubic interpolation, fault injection).
add_executable(proxguard-pxi-sim ${CMAKE_CURRENT_SOURCE_DIR}/pxi_sim/main.cpp)
target_link_libraries(proxguard-pxi-sim PRIVATE proxguard_cli proxguard::core Boost::headers Threads::Threads)
proxguard_setup_target(proxguard-pxi-sim)
# Boost.Asio 1.74's scheduler trips GCC 12's -Wnull-dereference after inlining (a false positive
# inside the library, not in our code).
target_compile_options(proxguard-pxi-sim PRIVATE -Wno-null-dereference)
if(PROXGUARD_SANITIZE STREQUAL "thread" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # Asio's handler recycling uses std::atomic_thread_fence, which GCC's -Wtsan reports as
  # unsupported; the warning is about Asio internals (our own code uses no standalone fence).
  target_compile_options(proxguard-pxi-sim PRIVATE -Wno-tsan)
endif()
install(TARGETS proxguard-pxi-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# proxguardctl: client of the proxguardd control socket (docs/control-protocol.md).
add_executable(proxguardctl proxguardctl/main.cpp)
target_link_libraries(proxguardctl PRIVATE proxguard_cli proxguard::core)
proxguard_setup_target(proxguardctl)
install(TARGETS proxguardctl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
