# proxguard_cli: the command-line layer every program links (tools/common/cli.hpp).
find_package(CLI11 CONFIG REQUIRED)
find_package(Git QUIET)

# --version prints "<program> <PROJECT_VERSION>+git.<commit>": the commit of the source checkout,
# re-read on every build (cmake/GitCommit.cmake rewrites the header only when it changes).
set(PROXGUARD_GIT_COMMIT_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/proxguard_git_commit.hpp)
add_custom_target(proxguard_git_commit
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${PROXGUARD_GIT_COMMIT_HEADER}
          -DGIT=${GIT_EXECUTABLE} -P ${PROJECT_SOURCE_DIR}/cmake/GitCommit.cmake
  BYPRODUCTS ${PROXGUARD_GIT_COMMIT_HEADER}
  COMMENT "git commit for --version")

add_library(proxguard_cli STATIC ${CMAKE_CURRENT_SOURCE_DIR}/cli.cpp)
add_dependencies(proxguard_cli proxguard_git_commit)
target_include_directories(proxguard_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(proxguard_cli PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(proxguard_cli PUBLIC CLI11::CLI11 proxguard::core)
target_compile_definitions(proxguard_cli PRIVATE PROXGUARD_VERSION="${PROJECT_VERSION}")
proxguard_setup_target(proxguard_cli)
# CLI11 2.1's inlined std::string handling trips GCC 12's -Wnull-dereference at -O2 (a false
# positive inside the library); PUBLIC because every user of the layer includes CLI11.
target_compile_options(proxguard_cli PUBLIC -Wno-null-dereference)
