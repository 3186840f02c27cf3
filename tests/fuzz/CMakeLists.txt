# libFuzzer targets (-DPROXGUARD_BUILD_FUZZERS=ON with clang). Each compiles only the sources
# it exercises, so a fuzz build does not need the whole library.
#   CXX=clang++ cmake -S . -B build-fuzz -DPROXGUARD_BUILD_FUZZERS=ON -DPROXGUARD_BUILD_TESTS=OFF
#   ninja -C build-fuzz control_request_fuzz && build-fuzz/tests/fuzz/control_request_fuzz -max_total_time=60
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "PROXGUARD_BUILD_FUZZERS needs clang (libFuzzer); CXX is ${CMAKE_CXX_COMPILER_ID}")
endif()
set(PROXGUARD_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer)
function(proxguard_fuzzer name)
  add_executable(${name} ${ARGN})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/lib/include)
  target_link_libraries(${name} PRIVATE nlohmann_json::nlohmann_json Eigen3::Eigen)
  target_compile_options(${name} PRIVATE ${PROXGUARD_FUZZ_FLAGS})
  target_link_options(${name} PRIVATE ${PROXGUARD_FUZZ_FLAGS})
  proxguard_setup_target(${name})
endfunction()
proxguard_fuzzer(control_request_fuzz control_request_fuzz.cpp ${PROJECT_SOURCE_DIR}/lib/src/control_protocol.cpp)
proxguard_fuzzer(fakenect_index_fuzz fakenect_index_fuzz.cpp ${PROJECT_SOURCE_DIR}/lib/src/recording.cpp
                 ${PROJECT_SOURCE_DIR}/lib/src/control_protocol.cpp)
