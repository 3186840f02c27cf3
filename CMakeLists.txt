cmake_minimum_required(VERSION 3.25)
project(proxguard VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Real-time collision avoidance and preparation for safe collision")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PROXGUARD_STRICT "Treat warnings as errors (CI)" OFF)
set(PROXGUARD_SANITIZE "" CACHE STRING "Sanitizers: empty, 'address,undefined' or 'thread'")
option(PROXGUARD_BUILD_TESTS "Build the tests" ${PROJECT_IS_TOP_LEVEL})
option(PROXGUARD_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
option(PROXGUARD_HARDENING "Debian's hardening flags: PIE, stack protector, FORTIFY, RELRO, BIND_NOW" ON)

# Hardening, the flags of Debian's `dpkg-buildflags` with hardening=+all, for every target:
# position-independent executables (-fPIE/-pie), -fstack-protector-strong,
# -fstack-clash-protection, -D_FORTIFY_SOURCE=2 (glibc's checked string and I/O functions; needs
# optimisation, so not in Debug), full RELRO (-z relro -z now: GOT read-only after start-up, no lazy
# binding). FORTIFY is off under the sanitizers and in fuzzer builds: ASan replaces the same libc
# functions and the checked variants would hide errors from it. tests/cli/hardening.sh checks the
# programs (readelf).
if(PROXGUARD_HARDENING)
  include(CheckPIESupported)
  check_pie_supported(OUTPUT_VARIABLE PROXGUARD_PIE_OUTPUT LANGUAGES C CXX)
  if(NOT CMAKE_CXX_LINK_PIE_SUPPORTED)
    message(FATAL_ERROR "PROXGUARD_HARDENING: the toolchain cannot link position-independent executables "
                        "(-DPROXGUARD_HARDENING=OFF to build without): ${PROXGUARD_PIE_OUTPUT}")
  endif()
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  add_compile_options(-fstack-protector-strong -fstack-clash-protection)
  if(NOT PROXGUARD_SANITIZE AND NOT PROXGUARD_BUILD_FUZZERS)
    set(optimised "$<CONFIG:Release,RelWithDebInfo,MinSizeRel>")
    add_compile_options("$<${optimised}:-U_FORTIFY_SOURCE>" "$<${optimised}:-D_FORTIFY_SOURCE=2>")
  endif()
  add_link_options(LINKER:-z,relro LINKER:-z,now)
endif()

# LLVM's lld (Debian package lld) when the compiler takes it: it links the test programs in
# less than half the CPU time of GNU ld (docs/reliability.md, CI time).
option(PROXGUARD_LLD "Link with lld when the compiler accepts -fuse-ld=lld" ON)
if(PROXGUARD_LLD)
  include(CheckLinkerFlag)
  check_linker_flag(CXX "-fuse-ld=lld" PROXGUARD_HAVE_LLD)
  if(PROXGUARD_HAVE_LLD)
    add_link_options(-fuse-ld=lld)
  endif()
endif()

include(cmake/ProxguardWarnings.cmake)
include(cmake/ProxguardLayers.cmake)
include(GNUInstallDirs)
# Everything installed without a COMPONENT (the programs) belongs to the proxguard runtime
# package; cmake/Packaging.cmake names the other components.
set(CMAKE_INSTALL_DEFAULT_COMPONENT_NAME programs)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(Threads REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# URDF robot descriptions (lib/src/model/urdf.cpp): liburdfdom (with TinyXML and console_bridge)
# and assimp for the collision meshes.
find_package(urdfdom REQUIRED)
find_package(assimp REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBFREENECT REQUIRED IMPORTED_TARGET libfreenect)
pkg_check_modules(LIBSYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
pkg_check_modules(LIBPNG REQUIRED IMPORTED_TARGET libpng)
pkg_check_modules(LIBHWY REQUIRED IMPORTED_TARGET libhwy)

add_subdirectory(lib)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/daemon/CMakeLists.txt)
  add_subdirectory(daemon)
endif()
add_subdirectory(tools)

if(PROXGUARD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# Formatting: `check-format` fails when any tracked C++ file differs from .clang-format.
find_program(CLANG_FORMAT_EXE NAMES clang-format clang-format-14)
if(CLANG_FORMAT_EXE)
  file(GLOB_RECURSE PROXGUARD_FORMAT_SOURCES CONFIGURE_DEPENDS
       ${PROJECT_SOURCE_DIR}/lib/*.cpp ${PROJECT_SOURCE_DIR}/lib/*.hpp
       ${PROJECT_SOURCE_DIR}/daemon/*.cpp ${PROJECT_SOURCE_DIR}/daemon/*.hpp
       ${PROJECT_SOURCE_DIR}/tools/*.cpp ${PROJECT_SOURCE_DIR}/tools/*.hpp
       ${PROJECT_SOURCE_DIR}/tests/*.cpp ${PROJECT_SOURCE_DIR}/tests/*.hpp)
  add_custom_target(format COMMAND ${CLANG_FORMAT_EXE} -i ${PROXGUARD_FORMAT_SOURCES}
                    COMMENT "clang-format -i")
  add_custom_target(check-format COMMAND ${CLANG_FORMAT_EXE} --dry-run --Werror ${PROXGUARD_FORMAT_SOURCES}
                    COMMENT "clang-format --dry-run --Werror")
endif()
include(cmake/Packaging.cmake)
