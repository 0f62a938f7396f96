cmake_minimum_required(VERSION 3.25)
project(tessera VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(TESSERA_WERROR "Treat warnings as errors (CI)" OFF)
option(TESSERA_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)
option(TESSERA_BUILD_TESTS "Build the GoogleTest suite" ON)
# Two builds beside the main one, each of a part only, run by the main build's test suite:
option(TESSERA_TSAN "Only the transport and its tests, under ThreadSanitizer (the tsan preset)" OFF)
option(TESSERA_FUZZ "Only the file readers' libFuzzer targets, with clang (the fuzz preset)" OFF)
option(TESSERA_CHECK_BUILDS "Build the tsan and fuzz builds as parts of this one, and test with them" ON)

# Every dependency comes from Debian bookworm's packages (launch/setup installs them).
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(Threads REQUIRED)
find_package(Boost 1.74 REQUIRED)  # header-only: Interprocess
find_package(PkgConfig REQUIRED)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)

add_library(tessera_warnings INTERFACE)
target_compile_options(tessera_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
  -Wno-sign-conversion -Wno-missing-field-initializers -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
  $<$<BOOL:${TESSERA_WERROR}>:-Werror>)
if(TESSERA_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

if(TESSERA_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
  add_compile_definitions(TESSERA_TSAN)
  add_subdirectory(shared)
  enable_testing()
  add_subdirectory(tests/tsan)
  return()
endif()

find_package(glm REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(nlohmann_json REQUIRED)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)

if(TESSERA_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "TESSERA_FUZZ needs clang (libFuzzer): configure with the fuzz preset")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  add_subdirectory(shared)
  add_subdirectory(tests/fuzz)
  return()
endif()

find_package(Vulkan REQUIRED)
find_package(CLI11 REQUIRED)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

add_subdirectory(shaders)
add_subdirectory(shared)
add_subdirectory(worker)
add_subdirectory(coordinator)

if(TESSERA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
