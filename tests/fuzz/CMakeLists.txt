# libFuzzer targets (-DPROXGUARD_BUILD_FUZZERS=ON, clang). Each fuzzer compiles the sources it
# tests itself, so only they carry the coverage instrumentation. ctest labels: `fuzz` (a short
# smoke run, default suite when fuzzers are built) and `fuzz-long` (10 million executions).
# Seed corpora: tests/fuzz/corpus/<fuzzer>/ (optional).
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "PROXGUARD_BUILD_FUZZERS=ON needs clang: -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
endif()

set(PROXGUARD_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all)

function(proxguard_add_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES" ${ARGN})
  add_executable(${name} ${name}.cpp ${F_SOURCES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/lib/include)
  target_link_libraries(${name} PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json)
  target_compile_options(${name} PRIVATE ${PROXGUARD_FUZZ_FLAGS})
  target_link_options(${name} PRIVATE ${PROXGUARD_FUZZ_FLAGS})
  set(work ${CMAKE_CURRENT_BINARY_DIR}/corpus-${name})
  file(MAKE_DIRECTORY ${work})
  set(seeds ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  file(MAKE_DIRECTORY ${seeds})
  add_test(NAME fuzz_smoke.${name} COMMAND ${name} -runs=100000 -seed=1 ${work} ${seeds})
  set_tests_properties(fuzz_smoke.${name} PROPERTIES LABELS fuzz TIMEOUT 300)
  add_test(NAME fuzz_long.${name} COMMAND ${name} -runs=10000000 -seed=2 -print_final_stats=1 ${work} ${seeds})
  set_tests_properties(fuzz_long.${name} PROPERTIES LABELS fuzz-long TIMEOUT 7200)
endfunction()

proxguard_add_fuzzer(pxi_decoder_fuzz SOURCES ${PROJECT_SOURCE_DIR}/lib/src/pxi_protocol.cpp)
proxguard_add_fuzzer(control_request_fuzz SOURCES ${PROJECT_SOURCE_DIR}/lib/src/control_protocol.cpp)
proxguard_add_fuzzer(fakenect_index_fuzz SOURCES ${PROJECT_SOURCE_DIR}/lib/src/recording.cpp
                     ${PROJECT_SOURCE_DIR}/lib/src/control_protocol.cpp)
