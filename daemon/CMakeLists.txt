# proxguard::runtime: the daemon's threads-and-sockets layer (PXI link, ...), everything in
# daemon/ except main.cpp, so the daemon executable and the integration tests share it.
file(GLOB_RECURSE PROXGUARD_RUNTIME_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER PROXGUARD_RUNTIME_SOURCES EXCLUDE REGEX "/app/main\\.cpp$")
add_library(proxguard_runtime STATIC ${PROXGUARD_RUNTIME_SOURCES})
add_library(proxguard::runtime ALIAS proxguard_runtime)
target_include_directories(proxguard_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(proxguard_runtime PUBLIC proxguard::core Boost::headers Threads::Threads spdlog::spdlog
                      PkgConfig::LIBFREENECT PkgConfig::LIBSYSTEMD)
proxguard_setup_target(proxguard_runtime)
# Boost.Asio 1.74's scheduler trips GCC 12's -Wnull-dereference after inlining (a false positive
# inside the library, not in our code).
target_compile_options(proxguard_runtime PRIVATE -Wno-null-dereference)

# proxguardd: the daemon executable.
add_executable(proxguardd ${CMAKE_CURRENT_SOURCE_DIR}/app/main.cpp)
target_link_libraries(proxguardd PRIVATE proxguard::runtime)
proxguard_setup_target(proxguardd)
target_compile_options(proxguardd PRIVATE -Wno-null-dereference)
install(TARGETS proxguardd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
if(PROXGUARD_SANITIZE STREQUAL "thread" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # Asio's handler recycling uses std::atomic_thread_fence, which GCC's -Wtsan reports as
  # unsupported; the warning is about Asio internals (our own code uses no standalone fence).
  target_compile_options(proxguard_runtime PRIVATE -Wno-tsan)
endif()
