# libFuzzer targets (-DPROXGUARD_BUILD_FUZZERS=ON with clang).
#   cmake -S . -B build/asan -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang \
#         -DPROXGUARD_SANITIZE=address,undefined -DPROXGUARD_BUILD_FUZZERS=ON
#   ninja -C build/asan config_load_fuzz && build/asan/tests/fuzz/config_load_fuzz tests/fuzz/corpus/config_load_fuzz
# Seed corpora: tests/fuzz/corpus/<name>/ (read; new inputs go to <build>/tests/fuzz/corpus-<name>,
# crash artifacts to <build>/tests/fuzz/artifacts-<name>/). ctest labels: `fuzz` = a short smoke
# run (part of the default suite in a fuzz build, e.g. the sanitizer build of tools/run-tests
# --sanitizers), `fuzz-long` = 10 million executions (excluded by tools/run-tests; run with
# `ctest --test-dir build/asan -L fuzz-long`, results in docs/reliability.md).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "PROXGUARD_BUILD_FUZZERS needs clang (libFuzzer); CXX is ${CMAKE_CXX_COMPILER_ID}")
endif()
# The sanitizers the fuzzers are built with. The default (ASan + UBSan) is what the smoke runs of
# tools/run-tests --sanitizers use; 'undefined' (libFuzzer + UBSan, no ASan: 2-7x more
# executions per second) is for long runs whose corpus is then replayed once under the ASan build
# (`<asan-build>/tests/fuzz/<name> <corpus> -runs=0`), see docs/reliability.md. Configure such a
# build with PROXGUARD_SANITIZE empty or 'undefined' (that option applies to every target).
# 'none' (libFuzzer only) is for the coverage build of docs/reliability.md (configure it with
# CMAKE_CXX_FLAGS="-fprofile-instr-generate -fcoverage-mapping" and replay the corpora).
set(PROXGUARD_FUZZ_SANITIZE "address,undefined" CACHE STRING "Fuzzer sanitizers: 'address,undefined', 'undefined' or 'none'")
if(NOT PROXGUARD_FUZZ_SANITIZE MATCHES "^(address,undefined|undefined|none)$")
  message(FATAL_ERROR "PROXGUARD_FUZZ_SANITIZE='${PROXGUARD_FUZZ_SANITIZE}': must be address,undefined, undefined or none")
endif()
if(PROXGUARD_SANITIZE MATCHES "address" AND NOT PROXGUARD_FUZZ_SANITIZE MATCHES "address")
  message(FATAL_ERROR "PROXGUARD_FUZZ_SANITIZE='${PROXGUARD_FUZZ_SANITIZE}' with PROXGUARD_SANITIZE="
                      "'${PROXGUARD_SANITIZE}': ASan would still be on; leave PROXGUARD_SANITIZE empty or 'undefined'")
endif()
if(PROXGUARD_FUZZ_SANITIZE STREQUAL "none")
  set(proxguard_fuzz_extra "")
else()
  set(proxguard_fuzz_extra ",${PROXGUARD_FUZZ_SANITIZE}")
endif()
message(STATUS "proxguard fuzzers: -fsanitize=fuzzer${proxguard_fuzz_extra}")
set(PROXGUARD_FUZZ_FLAGS -fsanitize=fuzzer${proxguard_fuzz_extra} -fno-sanitize-recover=all -fno-omit-frame-pointer)

# The loaders' sources once more, with coverage instrumentation (fuzzer-no-link), for the
# fuzzers that exercise loaders spread over several files (config + robot + scenario + depth I/O).
# Whole layers by glob (a new file there is picked up), plus the loaders of the upper layers.
file(GLOB_RECURSE PROXGUARD_FUZZ_CORE_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/lib/src/core/*.cpp
     ${PROJECT_SOURCE_DIR}/lib/src/config/*.cpp ${PROJECT_SOURCE_DIR}/lib/src/model/*.cpp)
foreach(src sim/scenario sim/body_region sim/render perception/camera perception/depth perception/depth_io)
  list(APPEND PROXGUARD_FUZZ_CORE_SOURCES ${PROJECT_SOURCE_DIR}/lib/src/${src}.cpp)
endforeach()
add_library(proxguard_fuzz_core STATIC ${PROXGUARD_FUZZ_CORE_SOURCES})
target_include_directories(proxguard_fuzz_core PUBLIC ${PROJECT_SOURCE_DIR}/lib/include)
target_link_libraries(proxguard_fuzz_core PUBLIC Eigen3::Eigen yaml-cpp nlohmann_json::nlohmann_json
                      PkgConfig::LIBPNG PkgConfig::LIBHWY urdfdom::urdfdom_model assimp::assimp)
target_compile_features(proxguard_fuzz_core PUBLIC cxx_std_20)
target_compile_options(proxguard_fuzz_core PRIVATE -ffp-contract=off -fsanitize=fuzzer-no-link${proxguard_fuzz_extra}
                       -fno-sanitize-recover=all -fno-omit-frame-pointer)
proxguard_setup_target(proxguard_fuzz_core)

# proxguard_fuzzer(NAME SMOKE_RUNS SOURCES...): the executable, its smoke and long ctest entries.
function(proxguard_fuzzer name smoke_runs)
  add_executable(${name} ${ARGN})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/lib/include ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(${name} PRIVATE nlohmann_json::nlohmann_json Eigen3::Eigen)
  target_compile_options(${name} PRIVATE ${PROXGUARD_FUZZ_FLAGS})
  target_link_options(${name} PRIVATE ${PROXGUARD_FUZZ_FLAGS})
  target_compile_definitions(${name} PRIVATE PROXGUARD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  proxguard_setup_target(${name})
  set(seeds ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set(work ${CMAKE_CURRENT_BINARY_DIR}/corpus-${name})
  set(artifacts ${CMAKE_CURRENT_BINARY_DIR}/artifacts-${name}/)
  file(MAKE_DIRECTORY ${work} ${artifacts})
  set(common -artifact_prefix=${artifacts} -timeout=30 -print_final_stats=1)
  # A libFuzzer dictionary (tests/fuzz/dict/<name>.dict) when the target has one.
  set(dict ${CMAKE_CURRENT_SOURCE_DIR}/dict/${name}.dict)
  if(EXISTS ${dict})
    list(APPEND common -dict=${dict})
  endif()
  list(APPEND common ${work})
  foreach(dir ${seeds})
    if(IS_DIRECTORY ${dir})
      list(APPEND common ${dir})
    endif()
  endforeach()
  add_test(NAME fuzz_smoke.${name} COMMAND ${name} -runs=${smoke_runs} -max_total_time=20 -seed=1 ${common})
  set_tests_properties(fuzz_smoke.${name} PROPERTIES LABELS fuzz TIMEOUT 600)
  add_test(NAME fuzz_long.${name} COMMAND ${name} -runs=10000000 -seed=2 ${common})
  set_tests_properties(fuzz_long.${name} PROPERTIES LABELS fuzz-long TIMEOUT 36000)
endfunction()

proxguard_fuzzer(pxi_decoder_fuzz 50000 pxi_decoder_fuzz.cpp ${PROJECT_SOURCE_DIR}/lib/src/protocol/pxi_protocol.cpp)
# The control socket's real line reader: daemon/ops/control_server.cpp on a private socket.
proxguard_fuzzer(control_request_fuzz 50000 control_request_fuzz.cpp ${PROJECT_SOURCE_DIR}/lib/src/protocol/control_protocol.cpp
                 ${PROJECT_SOURCE_DIR}/lib/src/core/mode.cpp ${PROJECT_SOURCE_DIR}/daemon/ops/control_server.cpp)
target_include_directories(control_request_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/daemon)
target_link_libraries(control_request_fuzz PRIVATE Threads::Threads)
# recording.cpp reads depth PGMs through depth_io (in proxguard_fuzz_core, with core/mode.cpp).
proxguard_fuzzer(fakenect_index_fuzz 50000 fakenect_index_fuzz.cpp ${PROJECT_SOURCE_DIR}/lib/src/perception/recording.cpp)
target_link_libraries(fakenect_index_fuzz PRIVATE proxguard_fuzz_core)
foreach(name config_load_fuzz robot_load_fuzz scenario_load_fuzz depth_file_fuzz)
  proxguard_fuzzer(${name} 20000 ${name}.cpp)
  target_link_libraries(${name} PRIVATE proxguard_fuzz_core)
endforeach()
