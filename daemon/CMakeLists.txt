# The daemon's threads-and-sockets runtime, in folders (lowest first):
#   link      the PXI TCP link, real-time thread set-up helpers
#   sources   frame sources: libfreenect, recording replay, simulation
#   ops       operator path: control socket, metrics endpoint, sd_notify, logging, recorder
#   pipeline  the pinned capture / classify / control threads and their rings
#   app       the daemon's start-up, reload and shutdown; main()
# Each folder is an OBJECT library proxguard_daemon_<folder> compiled against a staged include
# folder that holds only its own and its lower folders' headers (cmake/ProxguardLayers.cmake), so
# an include against that order does not compile. proxguard::runtime is the static library of
# every folder but app/main.cpp: the daemon executable and the integration
# tests link it.
set(PROXGUARD_DAEMON_LAYERS link sources ops pipeline app)
set(PROXGUARD_DAEMON_DEPS_link)
set(PROXGUARD_DAEMON_DEPS_sources link)
set(PROXGUARD_DAEMON_DEPS_ops)
set(PROXGUARD_DAEMON_DEPS_pipeline link sources ops)
set(PROXGUARD_DAEMON_DEPS_app link sources ops pipeline)

add_library(proxguard_runtime STATIC)
add_library(proxguard::runtime ALIAS proxguard_runtime)
foreach(layer ${PROXGUARD_DAEMON_LAYERS})
  set(stage ${PROJECT_BINARY_DIR}/daemon/layers/${layer})
  proxguard_stage_layer(${stage} ${CMAKE_CURRENT_SOURCE_DIR} ${layer} ${PROXGUARD_DAEMON_DEPS_${layer}})
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/*.cpp)
  list(FILTER srcs EXCLUDE REGEX "/app/main\\.cpp$")
  add_library(proxguard_daemon_${layer} OBJECT ${srcs})
  target_include_directories(proxguard_daemon_${layer} PRIVATE ${stage})
  target_link_libraries(proxguard_daemon_${layer} PRIVATE proxguard::core Boost::headers Threads::Threads
                        spdlog::spdlog PkgConfig::LIBFREENECT PkgConfig::LIBSYSTEMD)
  proxguard_setup_target(proxguard_daemon_${layer})
  # Boost.Asio 1.74's scheduler trips GCC 12's -Wnull-dereference after inlining (a false
  # positive inside the library, not in our code).
  target_compile_options(proxguard_daemon_${layer} PRIVATE -Wno-null-dereference)
  if(PROXGUARD_SANITIZE STREQUAL "thread" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # Asio's handler recycling uses std::atomic_thread_fence, which GCC's -Wtsan reports as
    # unsupported; the warning is about Asio internals (our own code uses no standalone fence).
    target_compile_options(proxguard_daemon_${layer} PRIVATE -Wno-tsan)
  endif()
  target_sources(proxguard_runtime PRIVATE $<TARGET_OBJECTS:proxguard_daemon_${layer}>)
endforeach()
set_target_properties(proxguard_runtime PROPERTIES LINKER_LANGUAGE CXX)

# The live view's page (ops/view_page.html) embedded as a string: ops/view_server.hpp,
# view_page_html(). Editing the page re-runs the configure step.
set(PROXGUARD_VIEW_PAGE ${CMAKE_CURRENT_SOURCE_DIR}/ops/view_page.html)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROXGUARD_VIEW_PAGE})
file(READ ${PROXGUARD_VIEW_PAGE} PROXGUARD_VIEW_PAGE_TEXT)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/ops/view_page.cpp.in ${PROJECT_BINARY_DIR}/daemon/view_page.cpp @ONLY)
target_sources(proxguard_daemon_ops PRIVATE ${PROJECT_BINARY_DIR}/daemon/view_page.cpp)

# proxguard_build_info{version,commit}: the commit the build tree was configured from (only
# ops/build_info.cpp sees it, so a new commit recompiles one file). -DPROXGUARD_COMMIT= overrides.
if(NOT DEFINED PROXGUARD_COMMIT)
  find_package(Git QUIET)
  set(PROXGUARD_COMMIT unknown)
  if(GIT_FOUND)
    execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --short=12 HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                    OUTPUT_VARIABLE commit OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE rc)
    if(rc EQUAL 0 AND commit)
      execute_process(COMMAND ${GIT_EXECUTABLE} status --porcelain --untracked-files=no
                      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_VARIABLE dirty ERROR_QUIET)
      set(PROXGUARD_COMMIT ${commit})
      if(dirty)
        string(APPEND PROXGUARD_COMMIT -dirty)
      endif()
    endif()
  endif()
endif()
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/ops/build_info.cpp TARGET_DIRECTORY proxguard_daemon_ops
                            PROPERTIES COMPILE_DEFINITIONS
                            "PROXGUARD_VERSION=\"${PROJECT_VERSION}\";PROXGUARD_COMMIT=\"${PROXGUARD_COMMIT}\"")
target_include_directories(proxguard_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(proxguard_runtime PUBLIC proxguard::core Boost::headers Threads::Threads spdlog::spdlog
                      PkgConfig::LIBFREENECT PkgConfig::LIBSYSTEMD)
proxguard_setup_target(proxguard_runtime)

# proxguardd: the daemon executable.
add_executable(proxguardd ${CMAKE_CURRENT_SOURCE_DIR}/app/main.cpp)
target_link_libraries(proxguardd PRIVATE proxguard_cli proxguard::runtime)  # proxguard_cli: tools/common
proxguard_setup_target(proxguardd)
target_compile_options(proxguardd PRIVATE -Wno-null-dereference)
if(PROXGUARD_SANITIZE STREQUAL "thread" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(proxguardd PRIVATE -Wno-tsan)
endif()
install(TARGETS proxguardd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
