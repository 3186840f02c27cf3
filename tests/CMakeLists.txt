find_package(GTest REQUIRED)
include(GoogleTest)

# Where the real recordings live (../shared/data next to the checkout unless PROXGUARD_DATA is set).
if(DEFINED ENV{PROXGUARD_DATA})
  set(PROXGUARD_DATA_DEFAULT "$ENV{PROXGUARD_DATA}")
else()
  get_filename_component(PROXGUARD_DATA_DEFAULT "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)
endif()

# Unit tests: one executable per file in tests/unit, discovered by ctest.
# Extra libraries of single tests: set(PROXGUARD_TEST_LIBS_<name> targets...) before the loop.
# orocos KDL is a test-only dependency (independent FK/Jacobian reference for robot_test).
find_package(orocos_kdl REQUIRED)
set(PROXGUARD_TEST_LIBS_robot_test ${orocos_kdl_LIBRARIES})
# urdf_test: KDL as well, and TinyXML (through liburdfdom's target) to read the raw joint origins.
set(PROXGUARD_TEST_LIBS_urdf_test ${orocos_kdl_LIBRARIES} urdfdom::urdfdom_model)
set(PROXGUARD_TEST_LIBS_dynamics_test ${orocos_kdl_LIBRARIES} urdfdom::urdfdom_model)
# Operations pieces of the daemon, tested in-process against proxguard::runtime.
foreach(t control_server_test notify_test recorder_test metrics_server_test runtime_params_test
          log_format_test realtime_notes_test safe_file_test view_frame_test)
  set(PROXGUARD_TEST_LIBS_${t} proxguard::runtime)
endforeach()
list(APPEND PROXGUARD_TEST_LIBS_view_frame_test PkgConfig::LIBPNG)

set(PROXGUARD_SLOW_TESTS monte_carlo_study_test monte_carlo_test)
set(PROXGUARD_SLOW_CLI_TESTS simulate_mc layers study_shards)
file(GLOB PROXGUARD_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*/*_test.cpp)
foreach(src ${PROXGUARD_UNIT_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE proxguard::core GTest::gtest_main GTest::gmock)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  if(DEFINED PROXGUARD_TEST_LIBS_${name})
    target_link_libraries(${name} PRIVATE ${PROXGUARD_TEST_LIBS_${name}})
  endif()
  target_compile_definitions(${name} PRIVATE
    PROXGUARD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    PROXGUARD_BINARY_DIR="${PROJECT_BINARY_DIR}"
    PROXGUARD_DATA_DEFAULT="${PROXGUARD_DATA_DEFAULT}")
  proxguard_setup_target(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit
                       ENVIRONMENT "PROXGUARD_DATA=${PROXGUARD_DATA_DEFAULT}")
  # Label `slow`: whole Monte Carlo studies (numerics). They run in the quick suite; the
  # sanitizer stages leave them out (tools/run-tests). A list cannot pass through
  # gtest_discover_tests' PROPERTIES, so a script run after the discovered tests sets it.
  if(name IN_LIST PROXGUARD_SLOW_TESTS)
    set(script ${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake)
    file(WRITE ${script} "if(${name}_TESTS)\n  set_tests_properties(\${${name}_TESTS} PROPERTIES LABELS \"unit;slow\")\nendif()\n")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${script})
  endif()
endforeach()

# Boost.Asio 1.74's scheduler trips GCC 12's -Wnull-dereference after inlining (a false positive
# inside the library): the tests that run an Asio io_context (tests/support/web_client.hpp).
target_compile_options(view_frame_test PRIVATE -Wno-null-dereference)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/integration/CMakeLists.txt)
  add_subdirectory(integration)
endif()

# Command-line contract tests: tests/cli/<name>.sh TOOL SOURCE_DIR BINARY_DIR
file(GLOB PROXGUARD_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.sh)
foreach(script ${PROXGUARD_CLI_TESTS})
  get_filename_component(name ${script} NAME_WE)
  # A package of a sanitizer build cannot be linked by an ordinary consumer project (its static
  # library needs the sanitizer runtime) and has no manual pages: the package tests belong to
  # the plain builds.
  if(name MATCHES "^package_" AND PROXGUARD_SANITIZE)
    continue()
  endif()
  add_test(NAME cli.${name} COMMAND bash ${script} $<TARGET_FILE:proxguard> ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
  # exit 77: skipped (a tool the test needs is missing), shown as such by ctest
  set(labels cli)
  if(name IN_LIST PROXGUARD_SLOW_CLI_TESTS)
    list(APPEND labels slow)
  endif()
  set_tests_properties(cli.${name} PROPERTIES LABELS "${labels}" SKIP_RETURN_CODE 77
                       ENVIRONMENT "PROXGUARD_DATA=${PROXGUARD_DATA_DEFAULT}")
endforeach()

# Replays a recording through Debian's fakenect library (tests/unit/perception/recording_test.cpp).
add_executable(fakenect_probe support/fakenect_probe.cpp)
target_link_libraries(fakenect_probe PRIVATE PkgConfig::LIBFREENECT)
proxguard_setup_target(fakenect_probe)
if(TARGET recording_test)
  add_dependencies(recording_test fakenect_probe)
  target_compile_definitions(recording_test PRIVATE PROXGUARD_FAKENECT_PROBE="$<TARGET_FILE:fakenect_probe>")
endif()

if(PROXGUARD_BUILD_FUZZERS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/CMakeLists.txt)
  add_subdirectory(fuzz)
endif()
