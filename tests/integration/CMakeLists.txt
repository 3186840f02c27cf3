# Integration tests: GoogleTest executables that spawn the real tools (proxguard-pxi-sim, ...)
# as separate processes over loopback TCP. Label: integration.
if(TARGET proxguard_runtime AND TARGET proxguard-pxi-sim)
  add_executable(pxi_link_integration_test pxi_link_integration_test.cpp)
  target_link_libraries(pxi_link_integration_test PRIVATE proxguard::runtime GTest::gtest_main)
  target_include_directories(pxi_link_integration_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
  target_compile_definitions(pxi_link_integration_test PRIVATE
    PROXGUARD_PXI_SIM_PATH="$<TARGET_FILE:proxguard-pxi-sim>"
    PROXGUARD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    PROXGUARD_BINARY_DIR="${PROJECT_BINARY_DIR}"
    PROXGUARD_DATA_DEFAULT="${PROXGUARD_DATA_DEFAULT}")
  add_dependencies(pxi_link_integration_test proxguard-pxi-sim)
  proxguard_setup_target(pxi_link_integration_test)
  gtest_discover_tests(pxi_link_integration_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration TIMEOUT 60)
endif()
