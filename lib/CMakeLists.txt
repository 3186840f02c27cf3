# proxguard::core: the algorithms of the paper. No threads, no sockets, no global state.
file(GLOB_RECURSE PROXGUARD_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(proxguard_core ${PROXGUARD_CORE_SOURCES})
add_library(proxguard::core ALIAS proxguard_core)
set_target_properties(proxguard_core PROPERTIES EXPORT_NAME core OUTPUT_NAME proxguard POSITION_INDEPENDENT_CODE ON)
target_include_directories(proxguard_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(proxguard_core PUBLIC Eigen3::Eigen yaml-cpp spdlog::spdlog nlohmann_json::nlohmann_json
                      PRIVATE PkgConfig::LIBPNG)
target_compile_features(proxguard_core PUBLIC cxx_std_20)
proxguard_setup_target(proxguard_core)
# The scalar reference and the SIMD classification pass must round identically (labels are
# compared bit for bit): no contraction of a*b+c into FMA anywhere in the library.
target_compile_options(proxguard_core PRIVATE -ffp-contract=off)
# Highway is used header-only (classify_simd.cpp dispatches itself): linking libhwy.so would
# run its load-time RDTSCP, which valgrind cannot execute.
target_include_directories(proxguard_core SYSTEM PRIVATE ${LIBHWY_INCLUDE_DIRS})
# Highway's foreach_target.h re-includes classify_simd.cpp by a path relative to the include path.
target_include_directories(proxguard_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR}/src/perception)
