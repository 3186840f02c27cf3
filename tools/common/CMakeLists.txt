# proxguard_cli: the command-line layer every program links (tools/common/cli.hpp).
find_package(CLI11 CONFIG REQUIRED)
add_library(proxguard_cli STATIC ${CMAKE_CURRENT_SOURCE_DIR}/cli.cpp)
target_include_directories(proxguard_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(proxguard_cli PUBLIC CLI11::CLI11 proxguard::core)
target_compile_definitions(proxguard_cli PRIVATE PROXGUARD_VERSION="${PROJECT_VERSION}")
proxguard_setup_target(proxguard_cli)
# CLI11 2.1's inlined std::string handling trips GCC 12's -Wnull-dereference at -O2 (a false
# positive inside the library); PUBLIC because every user of the layer includes CLI11.
target_compile_options(proxguard_cli PUBLIC -Wno-null-dereference)
