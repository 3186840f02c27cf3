# The algorithms of the paper, in layers (lowest first). No threads, no sockets, no global state.
#
#   core        types, errors, the daemon mode
#   rt          SPSC ring, latest-value channel, histogram, deadline accounting, repeat limiter
#   config      configuration schema and loading, the YAML reader
#   model       robot description, kinematics, cylinders
#   perception  camera, depth decoding and files, classification, calibration, recordings
#   control     repulsive, preparatory, constraint, controller, tracking, state check, speed and separation monitoring
#   protocol    PXI frames, control socket requests and status, metrics text
#   sim         renderer, scenarios, simulator, Monte Carlo study, trajectories
#
# Each layer is an OBJECT library `proxguard_layer_<layer>` built from
# lib/src/<layer>/ that links only the layers below it. A layer compiles against a staged
# include folder (<build>/lib/layers/<layer>/proxguard/) that holds links to its own header
# folder and those of the layers it may use, nothing else: an include of a higher layer's
# header does not compile. `proxguard::core` is the one static library (libproxguard.a) built
# from every layer's objects; it is what the daemon, the tools, the tests and
# find_package(proxguard) users link.
set(PROXGUARD_LAYERS core rt config model perception control protocol sim)
# What each layer may include and link, besides itself (the full set below it that it uses).
set(PROXGUARD_LAYER_DEPS_core)
set(PROXGUARD_LAYER_DEPS_rt core)
set(PROXGUARD_LAYER_DEPS_config core)
set(PROXGUARD_LAYER_DEPS_model core config)
set(PROXGUARD_LAYER_DEPS_perception core rt config model)
set(PROXGUARD_LAYER_DEPS_control core rt config model perception)
set(PROXGUARD_LAYER_DEPS_protocol core rt config)
set(PROXGUARD_LAYER_DEPS_sim core rt config model perception control protocol)

# proxguard_layer_compile_setup(TARGET LAYER): the include folder and flags of LAYER's code.
function(proxguard_layer_compile_setup target layer)
  set(stage ${PROJECT_BINARY_DIR}/lib/layers/${layer})
  target_include_directories(${target} PRIVATE ${stage})
  target_link_libraries(${target} PRIVATE Eigen3::Eigen)
  target_compile_features(${target} PUBLIC cxx_std_20)
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  # The scalar reference and the SIMD classification pass must round identically (labels are
  # compared bit for bit): no contraction of a*b+c into FMA anywhere in the library.
  target_compile_options(${target} PRIVATE -ffp-contract=off)
  proxguard_setup_target(${target})
endfunction()

foreach(layer ${PROXGUARD_LAYERS})
  proxguard_stage_layer(${PROJECT_BINARY_DIR}/lib/layers/${layer}/proxguard ${CMAKE_CURRENT_SOURCE_DIR}/include/proxguard
                        ${layer} ${PROXGUARD_LAYER_DEPS_${layer}})
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/${layer}/*.cpp)
  add_library(proxguard_layer_${layer} OBJECT ${srcs})
  proxguard_layer_compile_setup(proxguard_layer_${layer} ${layer})
  foreach(dep ${PROXGUARD_LAYER_DEPS_${layer}})
    target_link_libraries(proxguard_layer_${layer} PRIVATE proxguard_layer_${dep})
  endforeach()
endforeach()

# Third-party libraries, each private to the layers that use it.
# yaml-cpp: only the config layer's reader (yaml_reader.hpp) uses it.
target_link_libraries(proxguard_layer_config PRIVATE yaml-cpp)
target_link_libraries(proxguard_layer_protocol PRIVATE nlohmann_json::nlohmann_json)
# liburdfdom (URDF model, TinyXML, console_bridge) and assimp (collision meshes): only the model
# layer's URDF loader.
target_link_libraries(proxguard_layer_model PRIVATE urdfdom::urdfdom_model assimp::assimp)
target_link_libraries(proxguard_layer_perception PRIVATE PkgConfig::LIBPNG)
# Highway is used header-only (classify_simd.cpp dispatches itself): linking libhwy.so would
# run its load-time RDTSCP, which valgrind cannot execute. Its foreach_target.h re-includes
# classify_simd.cpp by a path relative to the include path.
target_include_directories(proxguard_layer_perception SYSTEM PRIVATE ${LIBHWY_INCLUDE_DIRS})
target_include_directories(proxguard_layer_perception PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/perception)
# Sanitizer builds compile the SIMD pass for AVX3, AVX2, SSE4 and scalar, not SSSE3: SSSE3 runs
# the same code as SSE4 (the table lookups; AVX2 and AVX3 the 64-bit gathers), and each target
# costs minutes of clang's instrumented compile (tools/run-tests). The normal build has all.
if(PROXGUARD_SANITIZE)
  set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/src/perception/classify_simd.cpp APPEND PROPERTY
               COMPILE_DEFINITIONS "HWY_DISABLED_TARGETS=HWY_SSSE3")
endif()
# UBSan's pointer-overflow check makes clang 14 spend 9 minutes on this one file (every pointer
# step of the unrolled row loops of 16 instantiations x 3 targets gets a check; 73 s without it,
# measured on the 2-vCPU VM). It stays off for this file only: AddressSanitizer still checks
# every access the pass makes, and every other UBSan check stays on.
if(PROXGUARD_SANITIZE MATCHES "undefined")
  set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/src/perception/classify_simd.cpp APPEND PROPERTY
               COMPILE_OPTIONS "-fno-sanitize=pointer-overflow")
endif()

# The layering check (tests/cli/layers.sh): -DPROXGUARD_LAYER_PROBE=<layer>:<header> adds the
# target `proxguard_layer_probe`, one file of <layer> that includes <header>.
set(PROXGUARD_LAYER_PROBE "" CACHE STRING "Layering probe <layer>:<header> (tests only)")
if(PROXGUARD_LAYER_PROBE)
  string(REPLACE ":" ";" probe "${PROXGUARD_LAYER_PROBE}")
  list(GET probe 0 probe_layer)
  list(GET probe 1 probe_header)
  if(NOT probe_layer IN_LIST PROXGUARD_LAYERS)
    message(FATAL_ERROR "PROXGUARD_LAYER_PROBE='${PROXGUARD_LAYER_PROBE}': '${probe_layer}' is not a layer")
  endif()
  file(WRITE ${PROJECT_BINARY_DIR}/lib/layer_probe.cpp "#include \"${probe_header}\"\n")
  add_library(proxguard_layer_probe OBJECT EXCLUDE_FROM_ALL ${PROJECT_BINARY_DIR}/lib/layer_probe.cpp)
  proxguard_layer_compile_setup(proxguard_layer_probe ${probe_layer})
  target_link_libraries(proxguard_layer_probe PRIVATE yaml-cpp nlohmann_json::nlohmann_json)
endif()

# proxguard::core: every layer's objects in one static library.
add_library(proxguard_core STATIC)
add_library(proxguard::core ALIAS proxguard_core)
foreach(layer ${PROXGUARD_LAYERS})
  target_sources(proxguard_core PRIVATE $<TARGET_OBJECTS:proxguard_layer_${layer}>)
endforeach()
set_target_properties(proxguard_core PROPERTIES EXPORT_NAME core OUTPUT_NAME proxguard POSITION_INDEPENDENT_CODE ON
                      LINKER_LANGUAGE CXX)
target_include_directories(proxguard_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# Public: Eigen (types.hpp) and nlohmann-json (the control protocol's JSON requests and replies).
target_link_libraries(proxguard_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
                      PRIVATE yaml-cpp PkgConfig::LIBPNG urdfdom::urdfdom_model assimp::assimp)
target_compile_features(proxguard_core PUBLIC cxx_std_20)
