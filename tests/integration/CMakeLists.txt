# Integration tests: GoogleTest executables that spawn the real tools (proxguard-pxi-sim, ...)
# as separate processes over loopback TCP. Label: integration.
if(TARGET proxguard_runtime AND TARGET proxguard-pxi-sim)
  foreach(name pxi_link_integration_test pxi_link_alloc_test pxi_sim_test)
    add_executable(${name} ${name}.cpp)
    target_link_libraries(${name} PRIVATE proxguard::runtime GTest::gtest_main)
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
    target_compile_definitions(${name} PRIVATE
      PROXGUARD_PXI_SIM_PATH="$<TARGET_FILE:proxguard-pxi-sim>"
      PROXGUARD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      PROXGUARD_BINARY_DIR="${PROJECT_BINARY_DIR}"
      PROXGUARD_DATA_DEFAULT="${PROXGUARD_DATA_DEFAULT}")
    add_dependencies(${name} proxguard-pxi-sim)
    proxguard_setup_target(${name})
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration TIMEOUT 60)
  endforeach()
endif()

# proxguardd end to end: the daemon and the PXI simulator as separate processes.
if(TARGET proxguardd AND TARGET proxguard-pxi-sim)
  foreach(name daemon_integration_test daemon_faults_test daemon_state_faults_test daemon_notify_test
               daemon_recording_test daemon_e2e_test daemon_metrics_test control_socket_test daemon_persist_test
               daemon_two_sensors_test)
    add_executable(${name} ${name}.cpp)
    target_link_libraries(${name} PRIVATE proxguard::core GTest::gtest_main nlohmann_json::nlohmann_json)
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
    target_compile_definitions(${name} PRIVATE
      PROXGUARD_PXI_SIM_PATH="$<TARGET_FILE:proxguard-pxi-sim>"
      PROXGUARDD_PATH="$<TARGET_FILE:proxguardd>"
      PROXGUARDCTL_PATH="$<TARGET_FILE:proxguardctl>"
      PROXGUARD_TOOL_PATH="$<TARGET_FILE:proxguard>"
      PROXGUARD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      PROXGUARD_BINARY_DIR="${PROJECT_BINARY_DIR}"
      PROXGUARD_DATA_DEFAULT="${PROXGUARD_DATA_DEFAULT}")
    add_dependencies(${name} proxguard-pxi-sim proxguardd proxguardctl proxguard)
    proxguard_setup_target(${name})
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration TIMEOUT 120
                         RUN_SERIAL TRUE)
  endforeach()
endif()

# The live view (proxguardd's view server) over real sockets, and in a headless Chromium when
# Debian's chromium is installed (skipped otherwise).
if(TARGET proxguardd AND TARGET proxguard-pxi-sim)
  add_executable(daemon_view_test daemon_view_test.cpp)
  target_link_libraries(daemon_view_test PRIVATE proxguard::core GTest::gtest_main nlohmann_json::nlohmann_json
                        Boost::headers Threads::Threads PkgConfig::LIBPNG)
  target_include_directories(daemon_view_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
  target_compile_definitions(daemon_view_test PRIVATE
    PROXGUARD_PXI_SIM_PATH="$<TARGET_FILE:proxguard-pxi-sim>"
    PROXGUARDD_PATH="$<TARGET_FILE:proxguardd>"
    PROXGUARDCTL_PATH="$<TARGET_FILE:proxguardctl>"
    PROXGUARD_TOOL_PATH="$<TARGET_FILE:proxguard>"
    PROXGUARD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    PROXGUARD_BINARY_DIR="${PROJECT_BINARY_DIR}"
    PROXGUARD_DATA_DEFAULT="${PROXGUARD_DATA_DEFAULT}")
  add_dependencies(daemon_view_test proxguard-pxi-sim proxguardd proxguardctl proxguard)
  proxguard_setup_target(daemon_view_test)
  target_compile_options(daemon_view_test PRIVATE -Wno-null-dereference)
  gtest_discover_tests(daemon_view_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration TIMEOUT 180
                       RUN_SERIAL TRUE)
endif()

# The real-time path allocates nothing (in-process Pipeline + a proxguard-pxi-sim process) and
# the soak (proxguardd + proxguard-pxi-sim processes, label `soak`, outside the default suite).
if(TARGET proxguard_runtime AND TARGET proxguard-pxi-sim AND TARGET proxguardd)
  foreach(name rt_alloc_test soak_test)
    add_executable(${name} ${name}.cpp)
    target_link_libraries(${name} PRIVATE proxguard::runtime GTest::gtest_main)
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
    target_compile_definitions(${name} PRIVATE
      PROXGUARD_PXI_SIM_PATH="$<TARGET_FILE:proxguard-pxi-sim>"
      PROXGUARD_DAEMON_PATH="$<TARGET_FILE:proxguardd>"
      PROXGUARD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      PROXGUARD_BINARY_DIR="${PROJECT_BINARY_DIR}"
      PROXGUARD_DATA_DEFAULT="${PROXGUARD_DATA_DEFAULT}")
    add_dependencies(${name} proxguard-pxi-sim proxguardd)
    proxguard_setup_target(${name})
  endforeach()
  # backtrace_symbols_fd names the allocating functions of a failure (dynamic symbol table).
  set_target_properties(rt_alloc_test PROPERTIES ENABLE_EXPORTS ON)
  target_compile_options(rt_alloc_test PRIVATE -Wno-null-dereference)  # Boost.Asio 1.74 with GCC 12
  add_test(NAME rt_alloc_test COMMAND rt_alloc_test)
  set_tests_properties(rt_alloc_test PROPERTIES LABELS integration TIMEOUT 900)
  add_test(NAME soak_test COMMAND soak_test)
  set_tests_properties(soak_test PROPERTIES LABELS soak TIMEOUT 36000)
endif()
