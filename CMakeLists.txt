cmake_minimum_required(VERSION 3.20)
project(stride VERSION 0.1.0 LANGUAGES C CXX)

# Release by default: the solver and the 400 Hz loop are measured, never a Debug build.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(STRIDE_WERROR "Treat warnings in stride's own code as errors" ON)
set(STRIDE_DEPS_PREFIX "${CMAKE_SOURCE_DIR}/.deps" CACHE PATH
    "Project-local prefix written by tools/setup.sh (ProxSuite headers)")

list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(StrideWarnings)

find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED CONFIG)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
find_package(CHOLMOD REQUIRED)
find_package(LCM REQUIRED)
find_package(mujoco 2.2 REQUIRED CONFIG)
find_package(urdfdom REQUIRED)
find_package(OpenCVModules REQUIRED)
find_package(ProxSuiteHeaders REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(GTest REQUIRED)
find_package(Java 17 COMPONENTS Development REQUIRED)

# Ipopt's headers trip -Wunused-parameter: make the include path a system one.
get_target_property(_ipopt_inc PkgConfig::IPOPT INTERFACE_INCLUDE_DIRECTORIES)
set_target_properties(PkgConfig::IPOPT PROPERTIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES "${_ipopt_inc}")

# Where the robot description and shipped data live, for tools and tests.
set(STRIDE_SHARE_DIR "${CMAKE_SOURCE_DIR}" CACHE INTERNAL "")

enable_testing()
include(GoogleTest)

add_subdirectory(lcm_types)
add_subdirectory(core)
add_subdirectory(runtime)
add_subdirectory(sim)
add_subdirectory(tools)
add_subdirectory(test)
